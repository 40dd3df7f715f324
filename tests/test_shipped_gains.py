"""The shipped gains fly every paper mission on both plants, within the tracking bounds.

Acceptance bar for replacing autopilot/gains/*.yaml (e.g. with PSO gains): without wind,
rms 3-D error <= 0.10 m and max <= 0.30 m; with a 3 m/s wind (30 % gusts) the mission
still completes.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from autopilot.control import registry
from autopilot.control.gains import default_gains
from autopilot.flight.flight import Flight
from autopilot.flight.fly import fly_mission
from autopilot.mission.fleet_file import is_fleet_file
from autopilot.mission.yaml_file import load_mission
from sim.environment import wind_from_speed
from sim.params import SimParams

MISSIONS = sorted(p for p in (Path(__file__).resolve().parent.parent / "missions").glob("*.yaml")
                  if not is_fleet_file(p))  # a fleet file names missions, it is none
RMS_MAX_M = 0.10
MAX_MAX_M = 0.30


def test_all_four_paper_missions_are_present():
    assert {m.stem for m in MISSIONS} >= {"point_to_point", "square", "figure_eight_pid",
                                          "figure_eight_ibsm"}


@pytest.mark.parametrize("controller", registry.names())
@pytest.mark.parametrize("plant", ["paper", "full"])
def test_missions_complete_within_bounds(controller, plant):
    assert default_gains(controller).controller == controller
    for path in MISSIONS:
        flight = Flight(plant=plant, controller=controller)
        rec = fly_mission(load_mission(path), flight)
        m = rec.metrics()
        where = f"{controller}/{plant}/{path.stem}: {rec.reason}, {m}"
        assert rec.completed, where
        assert m["rms_error_m"] <= RMS_MAX_M, where
        assert m["max_error_m"] <= MAX_MAX_M, where


@pytest.mark.parametrize("controller", registry.names())
@pytest.mark.parametrize("plant", ["paper", "full"])
def test_missions_complete_in_wind(controller, plant):
    params = replace(SimParams(), environment=wind_from_speed(3.0))
    for path in MISSIONS:
        flight = Flight(plant=plant, controller=controller, params=params,
                        rng=np.random.default_rng(0))
        rec = fly_mission(load_mission(path), flight)
        assert rec.completed, f"{controller}/{plant}/{path.stem} in wind: {rec.reason}"
