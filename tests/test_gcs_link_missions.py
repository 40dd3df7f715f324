"""VehicleLink's missions against a scripted vehicle: upload, download and clear, the plan
forgotten when the vehicle restarts, one transfer at a time, a download without the
vehicle's home, and the guided legs (Lissajous curves) the GCS streams."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.interchange import load_any_mission
from autopilot.mission.items.lissajous import Lissajous
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Mission
from gcs.files.mission_plan import build_plan, planned_path
from gcs.link.events import PlanEvent, TransferEvent
from tests.support.gcs_fakes import MODES
from tests.support.gcs_link_rig import MISSIONS, Rig

R = mavlink2


@pytest.fixture
def rig(tmp_path) -> Rig:
    r = Rig(tmp_path)
    r.run(0.2)
    return r


def test_upload_download_and_clear(rig):
    mission = load_any_mission(f"{MISSIONS}/square.yaml")
    plan = build_plan(mission)
    h = rig.link.upload(plan)
    rig.run(0.1)
    assert h.ok and rig.link.plan is plan
    def key(it):
        return (it.seq, it.command, it.frame, it.x, it.y, it.z, np.float32(it.param1))

    assert list(map(key, rig.vehicle.missions.items)) == list(map(key, plan.items))
    progress = [e for e in rig.events if isinstance(e, TransferEvent)]
    assert progress[-1].finished and progress[-1].done == progress[-1].total == len(plan.items)
    assert any(isinstance(e, PlanEvent) and e.plan is plan for e in rig.events)
    d = rig.link.download()
    rig.run(0.1)
    assert d.ok and d.mission.items == mission.items
    assert rig.link.plan is plan  # same items: the known plan (with its guided legs) stays
    c = rig.link.clear_mission()
    rig.run(0.1)
    assert c.ok and rig.vehicle.missions.items == () and rig.link.plan is None


def test_vehicle_restart_forgets_the_plan(rig):
    rig.link.upload(build_plan(load_any_mission(f"{MISSIONS}/square.yaml")))
    rig.run(3.0)
    assert rig.link.plan is not None
    rig.vehicle.t0 = rig.now  # the vehicle's clock starts again
    rig.vehicle._next_pos = 0.0
    rig.run(0.1)
    assert rig.link.plan is None and any("vehicle restarted" in t for t in rig.logs())
    assert any(isinstance(e, PlanEvent) and e.plan is None for e in rig.events)


def test_transfer_without_vehicle_or_while_busy(tmp_path):
    r = Rig(tmp_path)
    h = r.link.download()
    assert h.done and h.error == "no vehicle connected"
    r.run(0.2)
    first = r.link.download()
    second = r.link.download()
    assert second.error == "another mission transfer is in progress"
    r.run(0.1)
    assert first.ok


def test_download_without_a_home_position_is_an_error(tmp_path):
    r = Rig(tmp_path, home=None)  # the vehicle never tells its home
    r.run(0.2)
    r.link.upload(build_plan(load_any_mission(f"{MISSIONS}/square.yaml")))
    r.run(0.1)
    d = r.link.download()
    r.run(1.0)
    assert not d.done  # items in, waiting for HOME_POSITION
    r.run(2.5)
    assert d.done and not d.ok and d.mission is None
    assert "home position is unknown" in d.error and "HOME_POSITION" in d.error
    assert any(c.command == R.MAV_CMD_GET_HOME_POSITION for c in r.vehicle.commands)
    assert any("mission download: the vehicle's home position is unknown" in t
               for t in r.logs())
    r.vehicle.home = (46.0, 7.0, 500.0)  # now it answers: the download places the mission
    d = r.link.download()
    r.run(0.2)
    assert d.ok and d.mission.home.lat_deg == pytest.approx(46.0)


def test_plan_replaces_lissajous_by_transit_and_hold():
    mission = load_any_mission(f"{MISSIONS}/figure_eight_pid.yaml")
    plan = build_plan(mission)
    cmds = [it.command for it in plan.items]
    assert cmds == [178, 22, 16, 19, 21]  # speed, takeoff, transit, hold placeholder, land
    (leg,) = plan.legs
    assert (leg.hold_seq, leg.resume_seq, leg.file_index) == (3, 4, 1)
    transit, hold = plan.items[2], plan.items[3]
    assert (transit.x, transit.y, transit.z) == (30000, 0, -3.0)  # local NED, m * 1e4
    assert (hold.x, hold.y, hold.z) == (transit.x, transit.y, transit.z)
    assert hold.param1 >= leg.curve.duration_s
    assert [plan.file_index(s) for s in range(5)] == [None, 0, 1, 1, 2]
    path = planned_path(mission)
    assert path[0] == (0.0, 0.0, 0.0) and path[1] == (0.0, 0.0, 3.0)
    assert path[-1][2] == 0.0 and len(path) > 400


def test_guided_leg_streams_the_curve_and_resumes_auto(tmp_path):
    r = Rig(tmp_path, speedup=20.0)
    r.run(0.2)
    curve = Lissajous(3, 3, 0.0785398, 0.1570796, 3, duration_s=4.0)
    mission = Mission("t", (Takeoff(3), curve, Waypoint(0, 0, 3)))
    plan = build_plan(mission)
    r.link.upload(plan)
    r.run(0.05)
    r.link.arm()
    r.link.start_mission()
    r.run(0.05)
    assert r.vehicle.custom_mode == MODES["AUTO"] and r.link.runner is None
    leg = plan.legs[0]
    r.vehicle.set_seq(leg.hold_seq)
    r.run(0.005, dt=0.001)
    assert r.link.runner is not None and r.vehicle.custom_mode == MODES["GUIDED"]
    r.run(0.1, dt=0.001)  # 2 s of vehicle time
    assert r.link.fresh_snapshot().streaming
    targets = r.vehicle.targets
    t = np.array([m.time_boot_ms for m in targets]) / 1000.0
    assert 35 <= len(targets) <= 45  # 20 Hz of vehicle time
    assert np.all(np.diff(t) > 0.03)
    t0 = r.link.runner.t0_s
    for m in targets[5::10]:
        pos, vel, acc = (a[0] for a in leg.curve.flown(np.array([m.time_boot_ms / 1000.0 - t0])))
        assert (m.x, m.y, m.z) == pytest.approx(tuple(pos), abs=2e-3)
        assert (m.vx, m.vy) == pytest.approx(tuple(vel[0:2]), abs=2e-3)
        assert (m.afx, m.afy) == pytest.approx(tuple(acc[0:2]), abs=2e-3)
    r.run(0.3, dt=0.001)  # past the end (duration 4 s + 2 s ramp = 6 s)
    assert r.link.runner.state == "done"
    assert r.vehicle.custom_mode == MODES["AUTO"] and r.vehicle.mission_seq == leg.resume_seq
    assert r.vehicle.pos_ned == pytest.approx(leg.curve.end_ned, abs=1e-3)
    r.run(0.5)
    assert r.link.runner.state == "done" and len(r.vehicle.targets) < 140  # not restarted


def test_guided_leg_stops_when_the_pilot_takes_over(tmp_path):
    r = Rig(tmp_path, speedup=20.0)
    r.run(0.2)
    plan = build_plan(load_any_mission(f"{MISSIONS}/figure_eight_pid.yaml"))
    r.link.upload(plan)
    r.run(0.05)  # the upload done: the vehicle refuses MISSION_START without a mission
    r.link.arm()
    r.link.start_mission()
    r.run(0.05)
    r.vehicle.set_seq(plan.legs[0].hold_seq)
    r.run(0.2, dt=0.002)
    r.link.land()
    r.run(0.1, dt=0.002)
    count = len(r.vehicle.targets)
    r.run(0.2, dt=0.002)
    assert r.link.runner.state == "aborted" and len(r.vehicle.targets) == count
    assert any("guided leg stopped" in t for t in r.logs())
