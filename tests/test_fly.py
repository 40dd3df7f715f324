"""Every paper mission flown offline, both plants, both controllers; the `fly` command."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autopilot.cli.fly import main as fly_main
from autopilot.flight.flight import Flight
from autopilot.flight.fly import fly_mission
from autopilot.mission.yaml_file import load_mission
from sim.environment import wind_from_speed
from sim.params import SimParams

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
PAPER = ["point_to_point", "square", "figure_eight_pid", "figure_eight_ibsm"]


@pytest.mark.parametrize("name", PAPER)
@pytest.mark.parametrize("plant", ["paper", "full"])
@pytest.mark.parametrize("controller", ["pid", "ibsm"])
def test_paper_missions_complete_within_bounds(name, plant, controller):
    mission = load_mission(MISSIONS / f"{name}.yaml")
    rec = fly_mission(mission, Flight(plant=plant, controller=controller))
    m = rec.metrics()
    assert rec.completed, rec.reason
    assert m["rms_error_m"] <= 0.10
    assert m["max_error_m"] <= 0.30
    reached = [e.index for e in rec.events if e.kind == "reached"]
    assert reached == list(range(len(mission.items)))
    assert rec.log[-1, 2] == 0.0  # on the ground


@pytest.mark.parametrize("name", PAPER)
@pytest.mark.parametrize("plant", ["paper", "full"])
@pytest.mark.parametrize("controller", ["pid", "ibsm", "se3"])
def test_paper_missions_track_in_3_m_s_wind_for_three_gust_seeds(name, plant, controller):
    """3 m/s from the north-east, gusts 0.9 m/s: every gust seed completes, within 0.25 m
    rms and 0.5 m max (0.10 and 0.30 in still air, above)."""
    mission = load_mission(MISSIONS / f"{name}.yaml")
    params = SimParams(environment=wind_from_speed(3.0, 45.0))
    for seed in (0, 1, 2):
        f = Flight(plant=plant, controller=controller, params=params,
                   rng=np.random.default_rng(seed))
        rec = fly_mission(mission, f)
        m = rec.metrics()
        assert rec.completed, (seed, rec.reason)
        assert m["rms_error_m"] <= 0.25 and m["max_error_m"] <= 0.5, (seed, m)


def test_step_option_flies_the_raw_setpoints():
    from autopilot.mission.items.land import Land
    from autopilot.mission.items.takeoff import Takeoff
    from autopilot.mission.items.waypoint import Waypoint
    from autopilot.mission.model import Mission

    m = Mission("steps", (Takeoff(5.0), Waypoint(5.0, 5.0, 5.0, step=True), Land()))
    rec = fly_mission(m, Flight())
    assert rec.completed
    # A raw step: the reference jumps, so the error right after it is the full 5*sqrt(2) m.
    assert rec.metrics()["max_error_m"] > 5.0


def test_fly_json_output(capsys, tmp_path):
    png, csv_path = tmp_path / "f.png", tmp_path / "f.csv"
    rc = fly_main([str(MISSIONS / "square.yaml"), "--json", "--plot", str(png),
                   "--csv", str(csv_path)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    for key in ("mission", "controller", "plant", "completed", "duration_s", "rms_error_m",
                "max_error_m", "itae", "final_pos_ned"):
        assert key in out
    assert out["mission"] == "square" and out["completed"] is True
    assert len(out["final_pos_ned"]) == 3
    assert png.stat().st_size > 10000
    lines = csv_path.read_text().splitlines()
    assert lines[0].startswith("t_s,north_m") and len(lines) > 1000


def test_fly_rejects_a_broken_mission_without_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nitems:\n  - waypoint: {x: 1, y: 2, zz: 3}\n")
    p = subprocess.run([sys.executable, "-m", "autopilot.cli", "fly", str(bad)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert "bad.yaml" in p.stderr and "item 1" in p.stderr and "zz" in p.stderr


def test_fly_rejects_unknown_controller(capsys):
    rc = fly_main([str(MISSIONS / "square.yaml"), "--controller", "lqr"])
    assert rc == 2
    assert "unknown controller 'lqr'" in capsys.readouterr().err
