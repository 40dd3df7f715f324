"""VehicleLink against the real vehicle in-process (tests.support.gcs_link_rig.VehicleRig:
the autopilot's Vehicle behind its VehicleProtocol, ideal sensing, on fake time):
heartbeats, the vehicle tracked, a lost link, packet loss, commands, the .tlog and
listeners. Its parameters and controller, missions and mission start:
tests/test_gcs_link_params.py, test_gcs_link_missions.py, test_gcs_link_start.py."""

from __future__ import annotations

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.interchange import load_any_mission
from autopilot.vehicle.modes import Mode
from gcs.files.mission_plan import build_plan
from gcs.files.tlog import read_tlog
from gcs.link.events import SnapshotEvent
from tests.support.gcs_link_rig import MISSIONS, VehicleRig

R = mavlink2


@pytest.fixture
def rig(tmp_path) -> VehicleRig:
    r = VehicleRig(tmp_path)
    r.connect()
    return r


def test_gcs_heartbeat_at_1hz_and_vehicle_tracked(rig):
    hb = [m for m in rig.transport.sent if m.get_type() == "HEARTBEAT"]
    assert hb and (hb[0].type, hb[0].autopilot) == (R.MAV_TYPE_GCS, R.MAV_AUTOPILOT_INVALID)
    before = len(hb)
    rig.run(6.0)
    hb = [m for m in rig.transport.sent if m.get_type() == "HEARTBEAT"]
    assert len(hb) - before == 6
    snap = rig.link.fresh_snapshot()
    assert snap.connected and (snap.sysid, snap.compid) == (1, 1)
    assert snap.mode == "STABILIZE" and not snap.armed
    window = rig.link.state.window_s  # the rate is counted over the link's last window
    heard = sum(rig.now - t < window for t, _m in rig.transport.heard)
    assert snap.msg_rate_hz == pytest.approx(heard / window, rel=0.05)
    assert snap.loss_pct == 0.0
    assert any("link up" in t for t in rig.logs())
    assert any(isinstance(e, SnapshotEvent) for e in rig.events)


def test_heartbeat_is_1hz_of_wall_time_at_any_speedup(tmp_path):
    """Like QGroundControl and MAVProxy: the vehicle counts link timeouts in wall time."""
    r = VehicleRig(tmp_path, speedup=20.0)
    r.run(2.0)
    before = sum(m.get_type() == "HEARTBEAT" for m in r.transport.sent)
    r.run(3.0)
    after = sum(m.get_type() == "HEARTBEAT" for m in r.transport.sent)
    assert r.link.clock_estimate.speedup == pytest.approx(20.0, rel=0.05)
    assert after - before == 3


def _last_heartbeat_s(rig: VehicleRig) -> float:
    """GCS time (s) the link was last handed a vehicle heartbeat."""
    return max(t for t, m in rig.transport.heard if m.get_type() == "HEARTBEAT")


def test_lost_link_is_reported_and_recovers(rig):
    rig.run(1.0)
    rig.transport.up = False  # the vehicle runs on, nothing gets through
    last = _last_heartbeat_s(rig)
    rig.until(lambda: not rig.link.fresh_snapshot().connected)
    timeout = rig.link.state.heartbeat_timeout_s  # 2 s
    assert rig.now - last == pytest.approx(timeout, abs=0.0105)  # lost when it runs out
    snap = rig.link.fresh_snapshot()
    assert not snap.connected and snap.heartbeat_age_s > timeout
    assert any("link lost" in t for t in rig.logs())
    rig.transport.up = True
    rig.until(lambda: rig.link.fresh_snapshot().connected, limit_s=1.1)  # next heartbeat
    assert [t for t in rig.logs() if "link up" in t][-1] == "link up: vehicle 1/1"


def test_packet_loss_from_sequence_gaps(tmp_path):
    r = VehicleRig(tmp_path)
    r.transport.drop_every = 4
    r.run(6.0)
    snap = r.link.fresh_snapshot()
    assert snap.loss_pct == pytest.approx(25.0, abs=3.0)


def test_command_accepted_refused_and_unanswered(rig):
    """The real vehicle refuses a takeoff while disarmed (DENIED, and says why); a
    command whose every COMMAND_ACK is lost on the wire goes unanswered."""
    h = rig.link.takeoff(4.0)
    rig.until(lambda: h.done)
    assert not h.accepted and h.message == "takeoff: refused (DENIED)"
    assert rig.ap.mode == Mode.GUIDED  # GUIDED first, as ArduCopter needs
    rig.until(lambda: "vehicle: Takeoff: not armed" in rig.logs())
    takeoff = [c for c in rig.vehicle.commands if c.command == R.MAV_CMD_NAV_TAKEOFF][-1]
    assert takeoff.param7 == 4.0
    h = rig.link.arm()
    rig.until(lambda: h.done)
    assert h.accepted and rig.ap.armed and h.message == "arm: accepted"
    rig.transport.drops.append(lambda m: m.get_type() == "COMMAND_ACK"
                               and m.command == R.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    start = rig.now
    h = rig.link.rtl()
    rig.until(lambda: h.done)
    assert rig.now - start > 4.5  # 10 attempts 0.5 s apart (gcs.protocol.command_client)
    assert "no answer" in h.message and "(10 tries)" in h.message
    tries = [c.confirmation for c in rig.vehicle.commands
             if c.command == R.MAV_CMD_NAV_RETURN_TO_LAUNCH]
    assert tries == list(range(10))


def test_set_mode_by_name_and_hold(rig):
    """AUTO by name (the real vehicle enters AUTO only with a mission), then hold."""
    up = rig.link.upload(build_plan(load_any_mission(f"{MISSIONS}/square.yaml")))
    rig.until(lambda: up.done)
    h = rig.link.set_mode("auto")
    rig.until(lambda: h.done)
    assert h.accepted and rig.ap.mode == 3
    rig.link.hold()
    rig.until(lambda: rig.link.fresh_snapshot().mode == "LOITER")  # by its heartbeat
    assert rig.ap.mode == 5


def test_link_up_asks_the_vehicle_for_its_banner(rig):
    """At link up the GCS sends MAV_CMD_DO_SEND_BANNER, so a vehicle started before the GCS
    says its `Controller: LABEL` again (the label is otherwise heard only at a change)."""
    assert any(c.command == R.MAV_CMD_DO_SEND_BANNER for c in rig.vehicle.commands)


def test_tlog_both_directions_readable_by_pymavlink(rig):
    h = rig.link.arm()
    rig.until(lambda: h.done)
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
