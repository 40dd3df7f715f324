"""VehicleLink's missions against the real vehicle in-process (tests.support.
gcs_link_rig.VehicleRig, ideal sensing, fake time): upload, download and clear, the plan
forgotten when the vehicle restarts, one transfer at a time, a download without the
vehicle's home, and the guided legs (Lissajous curves) the GCS streams as it flies."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.areas import FenceCircle, Geofence
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.items.lissajous import Lissajous
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Home, Mission
from autopilot.vehicle.mission import MissionState
from autopilot.vehicle.modes import Mode
from gcs.files.mission_plan import build_plan, planned_path
from gcs.link.events import PlanEvent, TransferEvent
from gcs.link.transfer_stages import HOME_WAIT_S
from tests.support.gcs_link_rig import MISSIONS, VehicleRig, on_ground

R = mavlink2


@pytest.fixture
def rig(tmp_path) -> VehicleRig:
    r = VehicleRig(tmp_path)
    r.connect()
    return r


def _square():
    return load_any_mission(f"{MISSIONS}/square.yaml")


def test_upload_download_and_clear(rig):
    mission = _square()
    plan = build_plan(mission)
    h = rig.link.upload(plan)
    rig.until(lambda: h.done)
    assert h.ok and rig.link.plan is plan

    def key(it):
        return (it.seq, it.command, it.frame, it.x, it.y, it.z, np.float32(it.param1))

    stored = rig.vehicle.proto.missions.items
    assert list(map(key, stored)) == list(map(key, plan.items))
    progress = [e for e in rig.events if isinstance(e, TransferEvent)]
    assert progress[-1].finished and progress[-1].done == progress[-1].total == len(plan.items)
    assert any(isinstance(e, PlanEvent) and e.plan is plan for e in rig.events)
    d = rig.link.download()
    rig.until(lambda: d.done)
    assert d.ok and d.mission.items == mission.items
    assert rig.link.plan is plan  # same items: the known plan (with its guided legs) stays
    c = rig.link.clear_mission()
    rig.until(lambda: c.done)
    assert c.ok and rig.vehicle.proto.missions.items == () and rig.link.plan is None
    assert rig.ap.plan is None


def test_vehicle_restart_forgets_the_plan(rig):
    h = rig.link.upload(build_plan(_square()))
    rig.run(3.0)
    assert h.ok and rig.link.plan is not None
    rig.restart()  # a new vehicle process: its clock starts again, nothing stored
    rig.until(lambda: rig.link.plan is None)
    assert any("vehicle restarted" in t for t in rig.logs())
    assert any(isinstance(e, PlanEvent) and e.plan is None for e in rig.events)


def test_transfer_without_vehicle_or_while_busy(tmp_path):
    r = VehicleRig(tmp_path)
    h = r.link.download()
    assert h.done and h.error == "no vehicle connected"
    r.connect()
    first = r.link.download()
    second = r.link.download()
    assert second.error == "another mission transfer is in progress"
    r.until(lambda: first.done)
    assert first.ok


def _no_home(msg) -> bool:
    return msg.get_type() == "HOME_POSITION"


def test_download_without_a_home_position_is_an_error(tmp_path):
    """The vehicle's every HOME_POSITION is lost on the wire (the real vehicle streams
    it and answers MAV_CMD_GET_HOME_POSITION with it), then they get through."""
    r = VehicleRig(tmp_path, ap=on_ground(Home(46.0, 7.0, 500.0)))
    r.transport.drops.append(_no_home)
    r.connect()
    up = r.link.upload(build_plan(_square()))
    r.until(lambda: up.done)
    asked = r.now
    d = r.link.download()
    r.until(lambda: d.done, limit_s=HOME_WAIT_S + 1.0)
    assert r.now - asked >= HOME_WAIT_S  # the items in, it waited for HOME_POSITION
    assert not d.ok and d.mission is None
    assert "home position is unknown" in d.error and "HOME_POSITION" in d.error
    assert any(c.command == R.MAV_CMD_GET_HOME_POSITION for c in r.vehicle.commands)
    assert any("mission download: the vehicle's home position is unknown" in t
               for t in r.logs())
    r.transport.drops.remove(_no_home)  # now it gets through: the download places the mission
    d = r.link.download()
    r.until(lambda: d.done)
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


def _flying_to_the_leg(r: VehicleRig, plan) -> None:
    """Upload ``plan``, arm, start it; run until the GCS streams its first guided leg (the
    vehicle reached the leg's hold item)."""
    up = r.link.upload(plan)
    r.until(lambda: up.done)
    assert up.ok
    arm = r.link.arm()
    r.until(lambda: arm.done)
    start = r.link.start_mission()
    r.until(lambda: start.done)
    assert arm.accepted and start.accepted
    assert r.ap.mode == Mode.AUTO and r.link.runner is None
    r.until(lambda: r.link.runner is not None, dt=0.001)
    assert r.vehicle.proto.mission.current_seq == plan.legs[0].hold_seq


def test_guided_leg_streams_the_curve_and_resumes_auto(tmp_path):
    r = VehicleRig(tmp_path, speedup=20.0)
    r.connect()
    curve = Lissajous(3, 3, 0.0785398, 0.1570796, 3, duration_s=4.0)
    mission = Mission("t", (Takeoff(3), curve, Waypoint(0, 0, 3)))
    plan = build_plan(mission)
    leg = plan.legs[0]
    _flying_to_the_leg(r, plan)
    r.until(lambda: r.ap.mode == Mode.GUIDED, limit_s=0.005, dt=0.001)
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
    r.until(lambda: r.link.runner.state == "done", dt=0.001)  # duration 4 s + 2 s ramp
    r.until(lambda: r.ap.mode == Mode.AUTO, limit_s=0.1, dt=0.001)
    assert r.vehicle.proto.mission.current_seq == leg.resume_seq
    last = r.vehicle.targets[-1]
    assert (last.x, last.y, last.z) == pytest.approx(leg.curve.end_ned, abs=1e-3)
    assert tuple(r.ap.flight.pos_ned) == pytest.approx(leg.curve.end_ned, abs=0.05)
    count = len(r.vehicle.targets)
    r.until(lambda: r.ap.mission_state == MissionState.COMPLETE)  # the last waypoint
    assert r.link.runner.state == "done" and len(r.vehicle.targets) == count  # not restarted


def test_guided_leg_stops_when_the_pilot_takes_over(tmp_path):
    r = VehicleRig(tmp_path, speedup=20.0)
    r.connect()
    plan = build_plan(load_any_mission(f"{MISSIONS}/figure_eight_pid.yaml"))
    _flying_to_the_leg(r, plan)
    r.run(0.2, dt=0.002)
    land = r.link.land()
    r.until(lambda: r.link.runner.state == "aborted", dt=0.002)
    assert any("guided leg stopped" in t for t in r.logs())
    count = len(r.vehicle.targets)
    r.until(lambda: land.done and not r.ap.armed, dt=0.002)  # down, disarmed
    assert land.accepted and r.link.runner.state == "aborted"
    assert len(r.vehicle.targets) == count


# ---- fly mission refused: the vehicle's reason, as arm-and-start gives it ---------------

def _warnings_after(r: VehicleRig, t: float) -> list[str]:
    """The vehicle's warning (or worse) STATUSTEXTs the link heard from GCS time ``t`` on."""
    return [m.text for s, m in r.transport.heard if s >= t and m.get_type() == "STATUSTEXT"
            and m.severity <= R.MAV_SEVERITY_WARNING]


def test_fly_mission_refused_auto_says_the_vehicles_reason(rig):
    """The real vehicle refuses AUTO without a mission, and says why after its ACK."""
    t = rig.now
    done = rig.link.fly_mission()
    rig.until(lambda: done.done)
    assert not done.accepted and done.result == R.MAV_RESULT_DENIED
    (why,) = _warnings_after(rig, t)
    assert why == "Mode change to AUTO refused: no mission"
    assert done.message == f"fly mission: not started: mode AUTO refused (DENIED): {why}"
    assert rig.logs().count(done.message) == 1
    rig.settle()
    assert R.MAV_CMD_COMPONENT_ARM_DISARM not in [m.command for m in rig.vehicle.commands]
    assert not rig.ap.armed and rig.ap.mode == Mode.STABILIZE


def test_fly_mission_refused_arm_says_the_vehicles_reason(rig):
    """In an exclusion circle of its enabled fence the vehicle takes AUTO, then refuses to
    arm (its PreArm text trailing the ACK)."""
    fenced = replace(_square(), fence=Geofence(circles=(FenceCircle(0.0, 0.0, 5.0, False),)))
    up = rig.link.upload_mission(fenced)
    rig.until(lambda: up.done)
    on = rig.link.set_param("FENCE_ENABLE", 1)
    rig.until(lambda: on.done)
    assert up.ok and on.accepted
    t = rig.now
    done = rig.link.fly_mission()
    rig.until(lambda: done.done)
    assert not done.accepted and done.result == R.MAV_RESULT_DENIED
    (why,) = _warnings_after(rig, t)
    assert why.startswith("PreArm:")
    assert done.message == f"fly mission: not started: arm refused (DENIED): {why}"
    assert rig.logs().count(done.message) == 1
    assert rig.ap.mode == Mode.AUTO and not rig.ap.armed
