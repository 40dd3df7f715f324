"""VehicleLink against a scripted vehicle (fake transport, fake time): heartbeats, the
vehicle tracked, a lost link, packet loss, commands, the .tlog and listeners. Its
parameters and controller, missions and mission start: tests/test_gcs_link_params.py,
test_gcs_link_missions.py, test_gcs_link_start.py."""

from __future__ import annotations

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.files.tlog import read_tlog
from gcs.link.events import SnapshotEvent
from tests.support.gcs_fakes import MODES
from tests.support.gcs_link_rig import Rig

R = mavlink2


@pytest.fixture
def rig(tmp_path) -> Rig:
    r = Rig(tmp_path)
    r.run(0.2)
    return r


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
    rig.run(4.5)  # 10 attempts 0.5 s apart (the retry policy of gcs.protocol.command_client)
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


def test_link_up_asks_the_vehicle_for_its_banner(rig):
    """At link up the GCS sends MAV_CMD_DO_SEND_BANNER, so a vehicle started before the GCS
    says its `Controller: LABEL` again (the label is otherwise heard only at a change)."""
    assert any(c.command == R.MAV_CMD_DO_SEND_BANNER for c in rig.vehicle.commands)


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
