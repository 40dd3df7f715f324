"""The acceptance flights in wind: they fly what `autopilot fly` flies, and they refuse
gains that do not hold a track in wind."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from autopilot.cli import fly as fly_cli
from autopilot.cli import tune as tune_cli
from autopilot.control.gains import default_gains
from autopilot.tuning.acceptance import (
    WIND_COMPLETE_M_S,
    WIND_MISSIONS,
    WIND_RMS_M_S,
    WIND_SEEDS,
    wind_failures,
    wind_flight,
    wind_missions,
)

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


@pytest.fixture(scope="module")
def missions():
    return wind_missions(MISSIONS)


def test_the_bar_is_the_square_and_the_figure_eight_at_6_and_8_m_s_over_three_seeds():
    assert WIND_MISSIONS == ("square", "figure_eight_pid")
    assert (WIND_RMS_M_S, WIND_COMPLETE_M_S, WIND_SEEDS) == (6.0, 8.0, (0, 1, 2))


def test_a_wind_flight_is_the_flight_autopilot_fly_flies(missions, capsys):
    """Oracle: the user's command, `autopilot fly missions/square.yaml --plant full
    --controller ibsm --wind-m-s 6 --seed 1 --json`, through its own CLI."""
    argv = [str(MISSIONS / "square.yaml"), "--plant", "full", "--controller", "ibsm",
            "--wind-m-s", "6", "--seed", "1", "--json"]
    assert fly_cli.main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    m = wind_flight(default_gains("ibsm"), "full", missions["square"], 6.0, 1)
    assert m["completed"] == doc["completed"] is True
    assert m["rms_error_m"] == pytest.approx(doc["rms_error_m"], rel=1e-9)
    assert m["max_error_m"] == pytest.approx(doc["max_error_m"], rel=1e-9)


def test_the_shipped_ibsm_gains_hold_both_tracks_in_wind(missions):
    assert wind_failures(default_gains("ibsm"), "full", missions) == []


def test_gains_with_a_weak_position_loop_are_refused(missions):
    """PID with no position integrator and a third of its proportional gain: in 6 m/s of
    wind the square drifts beyond the bar."""
    g = default_gains("pid")
    for ch in ("x", "y"):
        g = g.replace(ch, "ki", 0.0).replace(ch, "kp", g.get(ch, "kp") / 3.0)
    why = wind_failures(g, "full", {"square": missions["square"]})
    assert any("square in 6 m/s wind" in w and ("rms" in w or "does not complete" in w)
               for w in why), why


def test_a_missing_missions_folder_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=str(tmp_path)):
        wind_missions(tmp_path)


def test_tune_refuses_a_missions_folder_without_the_wind_missions(tmp_path, capsys):
    argv = ["--controller", "pid", "--seeds", "0-1", "--missions", str(tmp_path)]
    assert tune_cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "--missions" in err and "square.yaml not found" in err
