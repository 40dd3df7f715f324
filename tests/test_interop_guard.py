"""A third-party client that is not installed fails the interop tests under CI
(``CI=true``) and only skips them elsewhere, so a broken install cannot turn them into
silent skips while CI stays green."""

from __future__ import annotations

import pytest

from tests.support.interop import client_missing


def test_a_missing_client_fails_under_ci(monkeypatch):
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true: a missing client fails"):
        client_missing("mavsdk is not installed")


@pytest.mark.parametrize("ci", ["", "false"])
def test_a_missing_client_skips_elsewhere(monkeypatch, ci):
    monkeypatch.setenv("CI", ci)
    with pytest.raises(pytest.skip.Exception, match="mavsdk is not installed"):
        client_missing("mavsdk is not installed")
