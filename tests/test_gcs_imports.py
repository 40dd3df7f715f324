"""The ground station loads only the shared, pure packages: importing its entry points in a
fresh interpreter leaves numba, the simulator and the vehicle's insides unloaded."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.support.gcs_vehicle import ROOT

FORBIDDEN = ("numba", "sim", "autopilot.flight", "autopilot.control", "autopilot.vehicle",
             "autopilot.mavlink", "autopilot.tuning", "autopilot.cli")

PROBE = """
import json, sys
import {module}
print(json.dumps(sorted(sys.modules)))
"""


def loaded_after_import(module: str) -> list[str]:
    """Module names in ``sys.modules`` after ``import module`` in a fresh interpreter."""
    out = subprocess.run([sys.executable, "-c", PROBE.format(module=module)], cwd=ROOT,
                         capture_output=True, text=True, check=True, timeout=120)
    return json.loads(out.stdout)


def forbidden(loaded: list[str]) -> list[str]:
    """The forbidden packages and their submodules among ``loaded``."""
    return [m for m in loaded if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)]


@pytest.mark.parametrize("module", ["gcs.ui.app", "gcs.cli.main", "gcs.cli.headless"])
def test_gcs_loads_no_vehicle_flight_control_or_kernel_module(module):
    loaded = loaded_after_import(module)
    assert module in loaded  # the probe really imported it
    assert forbidden(loaded) == []


def test_the_probe_sees_a_forbidden_import():
    """The oracle works: a control module and numba are seen when they are loaded."""
    loaded = loaded_after_import("autopilot.control.layout, numba")
    assert {"autopilot.control.layout", "numba"} <= set(forbidden(loaded))
