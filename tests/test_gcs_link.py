"""VehicleLink against a scripted vehicle: fake transport, fake time."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.interchange import load_any_mission
from autopilot.mission.items.lissajous import Lissajous
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Mission
from gcs.events import LogEvent, ParamEvent, PlanEvent, SnapshotEvent, TransferEvent
from gcs.flight_log import flight_metrics, track_from_messages
from gcs.guided import ClockEstimate
from gcs.link import VehicleLink
from gcs.mission_plan import build_plan, planned_path
from gcs.tlog import read_tlog
from gcs.vehicle_state import mode_name, mode_number
from tests.gcs_fakes import MODES, FakeTransport, FakeVehicle

R = mavlink2
MISSIONS = "missions"


class Rig:
    """A link and a fake vehicle on one fake clock."""

    def __init__(self, tmp_path=None, **vehicle_kw) -> None:
        self.vehicle = FakeVehicle(**vehicle_kw)
        self.transport = FakeTransport(self.vehicle)
        self.now = 0.0
        tlog = tmp_path / "t.tlog" if tmp_path is not None else None
        self.link = VehicleLink(transport=self.transport, tlog_path=tlog,
                                clock=lambda: self.now, wall_clock=lambda: 1.7e9 + self.now)
        self.events: list = []
        self.link.subscribe(self.events.append)

    def run(self, seconds: float, dt: float = 0.01) -> None:
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = round(self.now + dt, 9)
            self.transport.now = self.now
            self.vehicle.step(self.now)
            self.link.step()

    def logs(self) -> list[str]:
        return [e.text for e in self.events if isinstance(e, LogEvent)]


@pytest.fixture
def rig(tmp_path) -> Rig:
    r = Rig(tmp_path)
    r.run(0.2)
    return r


def test_mode_names_follow_arducopter_numbering():
    assert (mode_name(3), mode_name(4), mode_name(9), mode_name(42)) == (
        "AUTO", "GUIDED", "LAND", "MODE 42")
    assert mode_number("loiter") == 5
    with pytest.raises(ValueError, match="unknown mode"):
        mode_number("WARP")


def test_gcs_heartbeat_at_1hz_and_vehicle_tracked(rig):
    hb = [m for m in rig.transport.sent if m.get_type() == "HEARTBEAT"]
    assert hb and (hb[0].type, hb[0].autopilot) == (R.MAV_TYPE_GCS, R.MAV_AUTOPILOT_INVALID)
    before = len(hb)
    rig.run(3.0)
    hb = [m for m in rig.transport.sent if m.get_type() == "HEARTBEAT"]
    assert len(hb) - before == 3
    snap = rig.link.fresh_snapshot()
    assert snap.connected and (snap.sysid, snap.compid) == (1, 1)
    assert snap.mode == "STABILIZE" and not snap.armed
    assert snap.msg_rate_hz == pytest.approx(21.0, abs=2.0)  # 20 Hz position + 1 Hz heartbeat
    assert snap.loss_pct == 0.0
    assert any("link up" in t for t in rig.logs())
    assert any(isinstance(e, SnapshotEvent) for e in rig.events)


def test_heartbeat_is_1hz_of_wall_time_at_any_speedup(tmp_path):
    """Like QGroundControl and MAVProxy: the vehicle counts link timeouts in wall time."""
    r = Rig(tmp_path, speedup=20.0)
    r.run(2.0)
    before = sum(m.get_type() == "HEARTBEAT" for m in r.transport.sent)
    r.run(3.0)
    after = sum(m.get_type() == "HEARTBEAT" for m in r.transport.sent)
    assert r.link.clock_estimate.speedup == pytest.approx(20.0, rel=0.05)
    assert after - before == 3


def test_lost_link_is_reported_and_recovers(rig):
    rig.run(1.0)
    rig.vehicle.alive = False  # last heartbeat at 1.01 s
    rig.run(1.7)
    assert rig.link.fresh_snapshot().connected
    rig.run(0.3)
    snap = rig.link.fresh_snapshot()
    assert not snap.connected and snap.heartbeat_age_s > 2.0
    assert any("link lost" in t for t in rig.logs())
    rig.vehicle.alive = True
    rig.vehicle._next_hb = 0.0
    rig.run(0.1)
    assert rig.link.fresh_snapshot().connected
    assert [t for t in rig.logs() if "link up" in t][-1] == "link up: vehicle 1/1"


def test_packet_loss_from_sequence_gaps(tmp_path):
    r = Rig(tmp_path, drop_every=4)
    r.run(6.0)
    snap = r.link.fresh_snapshot()
    assert snap.loss_pct == pytest.approx(25.0, abs=3.0)


def test_command_accepted_refused_and_unanswered(rig):
    h = rig.link.arm()
    rig.run(0.05)
    assert h.accepted and rig.vehicle.armed and h.message == "arm: accepted"
    rig.vehicle.refuse[R.MAV_CMD_NAV_TAKEOFF] = R.MAV_RESULT_DENIED
    h = rig.link.takeoff(4.0)
    rig.run(0.05)
    assert h.done and not h.accepted and h.message == "takeoff: refused (DENIED)"
    assert rig.vehicle.custom_mode == MODES["GUIDED"]
    assert any("PreArm: test refusal" in t for t in rig.logs())
    takeoff = [c for c in rig.vehicle.commands if c.command == R.MAV_CMD_NAV_TAKEOFF][-1]
    assert takeoff.param7 == 4.0
    rig.vehicle.silent.add(R.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    h = rig.link.rtl()
    rig.run(4.5)  # 10 attempts 0.5 s apart (gcs.commands' retry policy)
    assert not h.done
    rig.run(1.0)
    assert h.done and "no answer" in h.message and "(10 tries)" in h.message
    tries = [c.confirmation for c in rig.vehicle.commands
             if c.command == R.MAV_CMD_NAV_RETURN_TO_LAUNCH]
    assert tries == list(range(10))


def test_set_mode_by_name_and_hold(rig):
    rig.link.set_mode("auto")
    rig.run(0.05)
    assert rig.vehicle.custom_mode == 3
    rig.link.hold()
    rig.run(1.1)
    assert rig.vehicle.custom_mode == 5 and rig.link.fresh_snapshot().mode == "LOITER"


def test_param_fetch_fills_gaps_and_set_shows_echo(tmp_path):
    r = Rig(tmp_path, drop_param_index=2)
    r.run(0.2)
    r.link.fetch_params()
    r.run(0.5)
    assert len(r.link.params.params) == 3 and r.link.params.fetching
    r.run(1.0)  # quiet for 1 s: the missing index is read by index
    assert sorted(r.link.params.params) == ["CTRL_TYPE", "PID_X_KD", "PID_X_KP", "WPNAV_SPEED"]
    assert not r.link.params.fetching and r.link.params.progress == (4, 4)
    assert r.link.params.params["WPNAV_SPEED"].value == 100.0  # cm/s, as the vehicle sends
    h = r.link.set_param("PID_X_KP", 0.75)
    r.run(0.05)
    assert h.accepted and h.echo == pytest.approx(0.75)
    assert r.vehicle.params.value("PID_X_KP") == 0.75
    echoes = [e for e in r.events if isinstance(e, ParamEvent) and e.echo]
    assert echoes[-1].entry.name == "PID_X_KP"
    h = r.link.set_param("PID_X_KP", -1.0)  # out of the vehicle's range (gains >= 0)
    r.run(0.05)
    assert h.done and not h.accepted and h.echo == pytest.approx(0.75)
    assert "refused, the vehicle kept 0.75" in h.message


def ctrl_sets(r: Rig) -> list[float]:
    """The CTRL_TYPE values the GCS sent, in order."""
    return [m.param_value for m in r.vehicle.received
            if m.get_type() == "PARAM_SET" and m.param_id == "CTRL_TYPE"]


def test_controller_shown_by_the_label_the_vehicle_announces(rig):
    assert rig.link.fresh_snapshot().controller == "CTRL_TYPE 0"  # read at link up, no label
    h = rig.link.set_controller("2")
    rig.run(0.05)
    snap = rig.link.fresh_snapshot()
    assert h.accepted and snap.ctrl_type == 2 and snap.controller == "SE3"
    assert any("vehicle: Controller: SE3" in t for t in rig.logs())


def test_controller_key_cycles_and_wraps_when_the_vehicle_refuses(rig):
    labels = []
    for _ in range(4):
        rig.link.cycle_controller()
        rig.run(0.05)
        labels.append(rig.link.fresh_snapshot().controller)
    assert labels == ["IBSM", "SE3", "PID", "IBSM"]  # CTRL_TYPE 3 refused: back to 0
    assert ctrl_sets(rig) == [1.0, 2.0, 3.0, 0.0, 1.0]
    assert any("no CTRL_TYPE 3: back to CTRL_TYPE 0" in t for t in rig.logs())


def test_controller_by_label_steps_ctrl_type_until_announced(rig):
    h = rig.link.set_controller("se3")
    rig.run(0.1)
    assert h.accepted and (h.ctrl_type, h.label) == (2, "SE3")
    assert ctrl_sets(rig) == [1.0, 2.0]  # 0 is the present value: skipped
    assert rig.vehicle.params.value("CTRL_TYPE") == 2
    h = rig.link.set_controller("SE3")  # announced already: nothing to send
    assert h.done and h.accepted and ctrl_sets(rig) == [1.0, 2.0]
    h = rig.link.set_controller("pid")
    rig.run(0.1)
    assert h.accepted and h.ctrl_type == 0 and rig.link.fresh_snapshot().controller == "PID"


def test_controller_label_the_vehicle_lacks_is_a_clear_error(rig):
    h = rig.link.set_controller("lqr")
    rig.run(0.2)
    assert h.done and not h.accepted
    assert h.error == ("the vehicle has no controller 'lqr' (CTRL_TYPE values it took "
                       "announced: IBSM, SE3, PID)")
    assert ctrl_sets(rig) == [1.0, 2.0, 3.0, 0.0]  # 3 refused; 0 (unlabelled) tried last
    with pytest.raises(ValueError, match="CTRL_TYPE must be >= 0"):
        rig.link.set_controller("-1")


def test_controller_label_needs_a_vehicle_that_announces(tmp_path):
    r = Rig(tmp_path, announce=False)
    r.run(0.2)
    h = r.link.set_controller("ibsm")
    r.run(4.0)
    assert h.done and not h.accepted and "announced no 'Controller: <label>'" in h.error
    h = r.link.set_controller("1")  # a number needs no announcement
    r.run(0.05)
    assert h.accepted and r.link.fresh_snapshot().controller == "CTRL_TYPE 1"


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


def test_clock_estimate_measures_speedup():
    c = ClockEstimate()
    assert c.now(0.0) is None
    for k in range(300):
        c.update(k * 0.01, 100.0 + k * 0.01 * 20.0)
    assert c.speedup == pytest.approx(20.0, rel=1e-6)
    assert c.now(2.995) == pytest.approx(100.0 + 2.995 * 20.0, rel=1e-6)


def test_tlog_both_directions_readable_by_pymavlink(rig):
    rig.link.arm()
    rig.run(0.5)
    path = rig.link.tlog_path
    rig.link.stop()
    assert rig.transport.closed
    mlog = mavutil.mavlink_connection(str(path))
    seen = []
    while (m := mlog.recv_match()) is not None:
        seen.append((m.get_srcSystem(), m.get_type(), m._timestamp))
    kinds = {(s, k) for s, k, _ in seen}
    assert {(255, "HEARTBEAT"), (255, "COMMAND_LONG"), (1, "HEARTBEAT"), (1, "COMMAND_ACK"),
            (1, "LOCAL_POSITION_NED")} <= kinds
    assert seen[0][2] == pytest.approx(1.7e9, abs=1.0)
    assert len(list(read_tlog(path))) == len(seen)


def test_flight_metrics_from_telemetry():
    mav = R.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = R.MAVLink(None)

    def wire(msg):
        (m,) = parser.parse_buffer(msg.pack(mav))
        return m

    msgs = [wire(mav.heartbeat_encode(15, 3, 128 | 1, 3, 4))]
    for k in range(201):
        t_ms = 1000 + 50 * k
        msgs.append(wire(mav.position_target_local_ned_encode(t_ms, 1, 0, 1.0 * k / 200, 0, -3,
                                                              0, 0, 0, 0, 0, 0, 0, 0)))
        off = 0.1 if k % 2 else -0.1
        msgs.append(wire(mav.local_position_ned_encode(t_ms, k / 200 + off, 0, -3, 0, 0, 0)))
        msgs.append(wire(mav.attitude_encode(t_ms, 0, 0, 0, 0, 0, 0)))
    track = track_from_messages(msgs)
    assert len(track.t_s) == 201 and track.armed.all()
    m = flight_metrics(track)
    assert m["rms_error_m"] == pytest.approx(0.1, rel=1e-6)
    assert m["max_error_m"] == pytest.approx(0.1, rel=1e-6)
    assert m["itae"] == pytest.approx(0.1 * 10.0 ** 2 / 2, rel=1e-3)
    assert math.isnan(flight_metrics(track_from_messages([]))["rms_error_m"])


def _vehicle_msg(name: str, *args):
    mav = R.MAVLink(None, srcSystem=1, srcComponent=1)
    (m,) = R.MAVLink(None).parse_buffer(getattr(mav, f"{name}_encode")(*args).pack(mav))
    return m


def test_statustext_chunks_are_joined():
    from gcs.statustext import StatusTextAssembler

    a = StatusTextAssembler()
    text = "Target ignored: targets are only followed in GUIDED mode, not AUTO"
    first = _vehicle_msg("statustext", 4, text[:50].encode(), 7, 0)
    second = _vehicle_msg("statustext", 4, text[50:].encode(), 7, 1)
    assert a.feed(first, 0.0) is None
    assert a.feed(second, 0.1) == (4, text)
    assert a.feed(_vehicle_msg("statustext", 6, b"Armed", 0, 0), 0.2) == (6, "Armed")
    assert a.feed(_vehicle_msg("statustext", 2, b"x" * 50, 9, 0), 1.0) is None
    assert a.flush(1.5) == [] and a.flush(2.0) == [(2, "x" * 50)]


def test_command_in_progress_waits_without_resending():
    from gcs.commands import Commands

    c = Commands(timeout_s=1.0, progress_timeout_s=5.0)
    h, (msg,) = c.send("takeoff", 22, (0, 0, 0, 0, 0, 0, 3.0), (1, 1), 0.0)
    assert (msg.command, msg.param7, msg.confirmation) == (22, 3.0, 0)
    ack = _vehicle_msg("command_ack", 22, R.MAV_RESULT_IN_PROGRESS, 50, 0, 255, 190)
    assert c.handle(ack, 0.5) == [] and not h.done
    assert c.poll(3.0) == ([], [])  # in progress: no resend within the progress timeout
    done = _vehicle_msg("command_ack", 22, R.MAV_RESULT_ACCEPTED, 100, 0, 255, 190)
    assert c.handle(done, 3.5) == [h] and h.accepted
    other = _vehicle_msg("command_ack", 22, R.MAV_RESULT_ACCEPTED, 0, 0, 200, 190)
    h2, _ = c.send("takeoff", 22, (), (1, 1), 4.0)
    assert c.handle(other, 4.1) == [] and not h2.done  # addressed to another GCS
    with pytest.raises(ValueError):
        c.send("bad", 22, (float("inf"),), (1, 1), 5.0)


def test_param_value_parsing():
    from gcs.params import ParamEntry, parse_value

    real = ParamEntry("PID_X_KP", 4.0, R.MAV_PARAM_TYPE_REAL32, 1)
    ints = ParamEntry("CTRL_TYPE", 0.0, R.MAV_PARAM_TYPE_INT8, 0)
    assert parse_value(real, " 4.5 ") == 4.5 and parse_value(ints, "1") == 1.0
    for entry, text, why in ((real, "abc", "not a number"), (real, "nan", "finite"),
                             (real, "", "not a number"), (ints, "0.5", "integer"),
                             (real, "1e39", "float32")):
        with pytest.raises(ValueError, match=why):
            parse_value(entry, text)
    assert ints.text() == "0" and real.text() == "4"


def test_metrics_use_the_last_flight_only():
    mav = R.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = R.MAVLink(None)

    def wire(msg):
        (m,) = parser.parse_buffer(msg.pack(mav))
        return m

    msgs = []
    for flight, err in ((0, 1.0), (1, 0.01)):
        msgs.append(wire(mav.heartbeat_encode(15, 3, 129, 3, 4)))  # armed
        for k in range(50):
            t = 1000 * (1 + 100 * flight) + 50 * k
            msgs.append(wire(mav.position_target_local_ned_encode(t, 1, 0, 0, 0, -2, 0, 0, 0,
                                                                  0, 0, 0, 0, 0)))
            msgs.append(wire(mav.local_position_ned_encode(t, err, 0, -2, 0, 0, 0)))
        msgs.append(wire(mav.heartbeat_encode(15, 3, 1, 3, 3)))  # disarmed
        msgs.append(wire(mav.local_position_ned_encode(t + 50, 0, 0, 0, 0, 0, 0)))
    m = flight_metrics(track_from_messages(msgs))
    assert m["max_error_m"] == pytest.approx(0.01, rel=1e-5)


def test_fly_mission_enters_auto_then_arms(rig):
    """One step from disarmed to flying: DO_SET_MODE AUTO, and only once it is accepted,
    ARM (the vehicle starts the mission as it arms; no MISSION_START to lose)."""
    done = rig.link.fly_mission()
    rig.run(0.3)
    assert done.accepted
    assert rig.vehicle.custom_mode == MODES["AUTO"] and rig.vehicle.armed
    cmds = [m.command for m in rig.vehicle.commands]
    assert cmds.index(R.MAV_CMD_DO_SET_MODE) < cmds.index(R.MAV_CMD_COMPONENT_ARM_DISARM)
    assert R.MAV_CMD_MISSION_START not in cmds


def test_fly_mission_does_not_arm_when_auto_is_refused(tmp_path):
    r = Rig(tmp_path, refuse={R.MAV_CMD_DO_SET_MODE: R.MAV_RESULT_DENIED})
    r.run(0.2)
    done = r.link.fly_mission()
    r.run(0.3)
    assert done.done and not done.accepted
    assert not r.vehicle.armed
    assert R.MAV_CMD_COMPONENT_ARM_DISARM not in [m.command for m in r.vehicle.commands]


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


def test_listener_exceptions_are_logged_once_with_traceback_and_counted(rig, caplog):
    def broken(event):
        raise RuntimeError("listener bug")

    with caplog.at_level("ERROR", logger="gcs.link"):
        rig.link.subscribe(broken)  # the replay raises already
        rig.run(0.5)
    assert rig.link.listener_errors > 5  # every event raised, the link kept going
    records = [rec for rec in caplog.records if rec.name == "gcs.link"]
    assert len(records) == 1 and records[0].exc_info is not None
    assert "listener bug" in caplog.text and "Traceback" in caplog.text
    assert rig.link.fresh_snapshot().connected


def test_controller_announcement_and_choice_parsing():
    from gcs.controller import announced_controller, parse_choice

    assert announced_controller("Controller: SE3") == "SE3"
    assert announced_controller("Controller:  IBSM ") == "IBSM"
    assert announced_controller("Controller:") is None
    assert announced_controller("PreArm: Controller: X") is None
    assert parse_choice("2") == 2 and parse_choice(" se3 ") == "se3"
    with pytest.raises(ValueError, match=">= 0"):
        parse_choice("-3")


def test_controller_select_when_the_echo_comes_before_the_announcement():
    from gcs.controller import ControllerSelect
    from gcs.params import ParamSetHandle

    sent: list[tuple[int, object]] = []

    def set_type(value, on_done):
        sent.append((value, on_done))
        return ParamSetHandle("CTRL_TYPE", float(value))

    select = ControllerSelect("ibsm", set_type, ctrl_type=0, label="PID")
    handle = select.start()
    assert [v for v, _ in sent] == [1]
    echo = ParamSetHandle("CTRL_TYPE", 1.0, on_done=sent[0][1])
    echo.finish(True, 1.0)
    select.poll(10.0)
    assert not handle.done  # accepted, the announcement not yet in
    select.on_announcement("IBSM")
    assert handle.accepted and (handle.ctrl_type, handle.label) == (1, "IBSM")


def test_link_up_asks_the_vehicle_for_its_banner(rig):
    """At link up the GCS sends MAV_CMD_DO_SEND_BANNER, so a vehicle started before the GCS
    says its `Controller: LABEL` again (the label is otherwise heard only at a change)."""
    assert any(c.command == R.MAV_CMD_DO_SEND_BANNER for c in rig.vehicle.commands)


def _uploaded(r: Rig) -> None:
    r.link.upload(build_plan(load_any_mission(f"{MISSIONS}/square.yaml")))
    r.run(0.1)
    assert r.link.plan is not None and r.link.fresh_snapshot().mission_total == 7


def test_arm_and_start_mission_guided_then_arm_then_start(rig):
    """As QGroundControl starts an ArduCopter on the ground: GUIDED, arm, MISSION_START,
    each only once the one before is accepted; the vehicle then flies the mission."""
    _uploaded(rig)
    before = len(rig.vehicle.commands)
    done = rig.link.arm_and_start_mission()
    rig.run(1.1)  # and a heartbeat
    assert done.accepted and done.message == "start mission: accepted"
    assert [m.command for m in rig.vehicle.commands[before:]] == [
        R.MAV_CMD_DO_SET_MODE, R.MAV_CMD_COMPONENT_ARM_DISARM, R.MAV_CMD_MISSION_START]
    assert rig.vehicle.commands[before].param2 == MODES["GUIDED"]
    snap = rig.link.fresh_snapshot()
    assert snap.armed and snap.mode == "AUTO" and snap.landed_state == "IN_AIR"
    assert snap.mission_state == R.MISSION_STATE_ACTIVE and rig.vehicle.flying_mission


def test_arm_and_start_mission_in_guided_skips_the_mode_change(rig):
    _uploaded(rig)
    rig.link.set_mode("GUIDED")
    rig.run(1.1)  # a heartbeat in GUIDED
    before = len(rig.vehicle.commands)
    done = rig.link.arm_and_start_mission()
    rig.run(0.2)
    assert done.accepted
    assert [m.command for m in rig.vehicle.commands[before:]] == [
        R.MAV_CMD_COMPONENT_ARM_DISARM, R.MAV_CMD_MISSION_START]


def test_arm_and_start_mission_refused_with_the_vehicles_reason(tmp_path):
    """The PreArm text trails the ACK (as the autopilot's vehicle sends it): the refusal
    waits for it, says it in one line, and nothing more is sent."""
    r = Rig(tmp_path, prearm="vehicle is moving")
    r.run(0.2)
    _uploaded(r)
    before = len(r.vehicle.commands)
    done = r.link.arm_and_start_mission()
    r.run(0.3)
    assert done.done and not done.accepted and done.result == R.MAV_RESULT_DENIED
    why = "start mission: not started: arm refused (DENIED): PreArm: vehicle is moving"
    assert done.message == why and r.logs().count(why) == 1
    assert [m.command for m in r.vehicle.commands[before:]] == [
        R.MAV_CMD_DO_SET_MODE, R.MAV_CMD_COMPONENT_ARM_DISARM]
    assert not r.vehicle.armed


def test_arm_and_start_mission_refusal_without_a_text_and_unanswered(tmp_path):
    r = Rig(tmp_path, refuse={R.MAV_CMD_MISSION_START: R.MAV_RESULT_FAILED})
    r.run(0.2)
    _uploaded(r)
    r.vehicle.emit = _drop_texts(r.vehicle.emit)
    done = r.link.arm_and_start_mission()
    r.run(0.2)
    assert not done.done  # waiting (REASON_WAIT_S) for the vehicle to say why
    r.run(0.5)
    assert done.message == ("start mission: not started: start mission refused (FAILED) "
                            "(the vehicle is armed: d disarms it)")
    r2 = Rig(tmp_path, silent={R.MAV_CMD_COMPONENT_ARM_DISARM})
    r2.run(0.2)
    _uploaded(r2)
    done = r2.link.arm_and_start_mission()
    r2.run(6.0)
    assert done.message == ("start mission: not started: arm: no answer from the vehicle "
                            "(10 tries)")
    assert R.MAV_CMD_MISSION_START not in [m.command for m in r2.vehicle.commands]


def _drop_texts(emit):
    def without_texts(msg):
        if msg.get_type() != "STATUSTEXT":
            emit(msg)
    return without_texts


def test_arm_and_start_mission_needs_a_vehicle_and_a_mission(tmp_path):
    r = Rig(tmp_path)
    with pytest.raises(ValueError, match=r"not connected to a vehicle \(no heartbeat yet\)"):
        r.link.arm_and_start_mission()
    r.run(0.2)
    before = len(r.vehicle.commands)
    with pytest.raises(ValueError, match="no mission on the vehicle"):
        r.link.arm_and_start_mission()
    r.run(0.2)
    assert r.vehicle.commands[before:] == [] and not r.vehicle.armed
