"""Reliability end to end: missions over seeded lossy links, hostile input and failsafes.

Three kinds of rig:
- the vehicle's and the GCS's mission protocol handlers over a ``FakeTimeLink`` on fake
  time (tests/support/mission_over_loss.py), fully reproducible from a seed;
- ``tests.support.gcs_vehicle.Autopilot`` behind a
  ``tests.support.lossy_relay.LossyRelay``, driven by the ground station's own code
  (``gcs.protocol.mission_client`` state machines over ``UdpLinks``, or a whole
  ``gcs.link.vehicle_link.VehicleLink``);
- ``tests.support.piloted.Piloted`` (a pymavlink connection) for byte-level hostile input
  and failsafes.
Fuzzing is in test_fuzz, signing in test_signing_process.  Unit-level robustness
(handlers with scripted messages and fake time) lives in test_mission_server,
test_mission_transfer, test_param_server, test_transport, test_vehicle and
test_vehicle_protocol; this file checks that it holds in the process.
"""

from __future__ import annotations

import math
import struct
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.codec import mav_items_to_mission, mission_to_mav_items
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission
from autopilot.mission.wire import MAX_RETRIES, RETRY_INTERVAL_S, decode_item
from autopilot.mission.yaml_dump import dump_mission
from autopilot.mission.yaml_file import load_mission
from gcs.link.events import SnapshotEvent
from gcs.link.vehicle_link import VehicleLink
from tests.support.autopilot_process import GUIDED, ROOT, square_items
from tests.support.gcs_vehicle import Autopilot
from tests.support.lossy_relay import Impairment, LossyRelay
from tests.support.mission_over_loss import Lane, lawnmower, run_lanes, upload_and_download
from tests.support.piloted import Piloted, hover_at

R = mavlink2
RTL = 6
HOME = Home()


# ---- helpers ---------------------------------------------------------------------------


def f32(value: float) -> bytes:
    """A float as MISSION_ITEM_INT carries it (NaN-safe equality)."""
    return struct.pack("<f", value)


def assert_same_items(got: list[MavItem], want: list[MavItem]) -> None:
    """Field by field, floats at the wire's float32 precision."""
    assert len(got) == len(want)
    for a, b in zip(got, want, strict=True):
        for f in fields(MavItem):
            va, vb = getattr(a, f.name), getattr(b, f.name)
            if isinstance(vb, float):
                assert f32(va) == f32(vb), (a.seq, f.name, va, vb)
            else:
                assert va == vb, (a.seq, f.name, va, vb)


# ---- 300 items through 30 % loss ------------------------------------------------------

# At 30 % loss each way a request/item round trip fails about half the time, so the
# spec's usual 5 retries per item would give up on ~1 item in 57.  The shipped policy
# (autopilot.mission.wire: 32 retries per item, every 0.25 s, at both ends) is what is
# tested here.  Each run's seed names its loss pattern (tests/support/lossy_relay.py: one
# generator per direction, seeded by the run's seed).
#
# On fake time (tests/support/mission_over_loss.py) the vehicle's and the GCS's protocol handlers
# run the shipped 0.25 s x 32 as it is, all 20 seeds in about 2 s, reproducibly.  Through
# the real process the run takes ~60 link seconds per direction, so CI runs two seeds
# at speedup 10 (~12 s of wall each); benchmarks/bench_reliability.py runs all 20.
LOSS = Impairment(loss=0.3, duplicate=0.2, max_delay_s=0.001)
FAKE_TIME_SEEDS = tuple(range(20))
PROCESS_SEEDS = (100, 101)
PROCESS_SPEEDUP = 10.0


def seeded_runs(seeds: tuple[int, ...], tmp_path: Path) -> list[tuple[int, list[MavItem],
                                                                     Mission]]:
    """Each seed's lawnmower, through its YAML file, as 300 local-frame MAVLink items."""
    runs = []
    for seed in seeds:
        path = tmp_path / f"lawnmower-{seed}.yaml"
        path.write_text(dump_mission(lawnmower(seed, home=HOME)))
        mission = load_mission(path)
        items = mission_to_mav_items(mission, HOME, frame="local")
        assert len(items) == 300
        runs.append((seed, items, mission))
    return runs


def test_300_item_mission_survives_30_percent_loss_in_20_seeded_fake_time_runs(tmp_path):
    """The vehicle's and the GCS's handlers, shipped retry policy, 20 distinct seeds."""
    assert (RETRY_INTERVAL_S, MAX_RETRIES) == (0.25, 32)  # the policy this is about
    runs = seeded_runs(FAKE_TIME_SEEDS, tmp_path)
    minimal = 2 * (300 + 2)  # COUNT/REQUEST_LIST, 300 request/item pairs, ACK, each way
    results = [upload_and_download(seed, items, LOSS) for seed, items, _ in runs]
    for r, (seed, items, mission) in zip(results, runs, strict=True):
        assert (r.upload.error, r.download.error) == (None, None), seed
        assert_same_items(list(r.committed), items)
        assert_same_items(r.downloaded, items)
        assert mav_items_to_mission(r.downloaded, HOME).items == mission.items
        assert len(r.datagrams) > 1.3 * minimal  # the loss made both ends retry
    for direction in ("to_vehicle", "to_client"):
        stats = [getattr(r, direction) for r in results]
        assert 0.27 < sum(s.dropped for s in stats) / sum(s.seen for s in stats) < 0.33
        assert all(s.duplicated > 0 for s in stats)
    print("fake link seconds per upload/download: "
          + ", ".join(f"{r.upload.duration_s:.0f}/{r.download.duration_s:.0f}"
                      for r in results))


def test_a_seeded_fake_time_run_is_reproducible_datagram_for_datagram():
    items = mission_to_mav_items(lawnmower(4, 40, home=HOME), HOME, frame="local")
    a, b = (upload_and_download(4, items, LOSS) for _ in range(2))
    assert a.datagrams == b.datagrams
    assert (a.upload, a.download, a.to_vehicle, a.to_client) == (
        b.upload, b.download, b.to_vehicle, b.to_client)
    other = upload_and_download(5, items, LOSS)
    assert other.datagrams != a.datagrams  # another seed, another loss pattern


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_300_item_mission_survives_30_percent_loss_through_the_process_in_2_seeded_runs(
        tmp_path):
    """The real vehicle behind the UDP relay, both ends at 0.25 s x 32 link seconds."""
    runs = seeded_runs(PROCESS_SEEDS, tmp_path)
    lanes = [Lane(tmp_path / f"lane{k}.log", PROCESS_SPEEDUP) for k in range(2)]
    try:
        results = run_lanes(lanes, [(s, items, LOSS) for s, items, _ in runs], 240.0)
    finally:
        for lane in lanes:
            lane.close()
    assert [r.seed for r in results] == list(PROCESS_SEEDS)
    for r, (seed, items, mission) in zip(results, runs, strict=True):
        assert (r.upload_error, r.download_error) == (None, None), seed
        assert_same_items(r.downloaded, items)
        assert mav_items_to_mission(r.downloaded, HOME).items == mission.items
        for s in (r.to_vehicle, r.to_client):
            assert 0.25 < s.dropped / s.seen < 0.35 and s.duplicated > 0, (seed, s)


# ---- a mission flight through 20 % loss -----------------------------------------------


@pytest.mark.slow
def test_square_mission_flies_to_completion_through_20_percent_loss(tmp_path):
    """The GCS link uploads, switches to AUTO, arms and watches the flight through a lossy
    relay, until the mission is complete and the vehicle landed and disarmed.

    AUTO is selected before arming (arming in AUTO starts the mission, as ArduCopter
    does), so a lost command can only delay the start.  The link's snapshots are
    recorded from its own thread: at 20x the whole flight is 2 s of wall time, shorter
    than a few command retries.
    """
    square = load_mission(ROOT / "missions" / "square.yaml")
    with LossyRelay(seed=11, impairment=Impairment(0.2, 0.1, 0.01)) as relay:
        # ideal sensing: where it landed is judged from telemetry, which is the truth
        # only then (on estimates it carries the GPS's decimetres)
        ap = Autopilot(relay.b_port, 20.0, tmp_path / "autopilot.log",
                       extra=("--sensors", "ideal")).start()
        link = VehicleLink(f"udpout:127.0.0.1:{relay.a_port}")
        seen: set[tuple[str, bool]] = set()
        link.subscribe(lambda ev: seen.add((ev.snapshot.mode, ev.snapshot.armed))
                       if isinstance(ev, SnapshotEvent) else None)
        link.start()
        try:
            assert link.wait_connected(30.0)
            upload = link.upload_mission(square)
            assert upload.wait(30.0) and upload.ok, upload.error
            for send in (lambda: link.set_mode("AUTO"), link.arm):  # in this order
                handle = send()
                assert handle.wait(10.0) and handle.accepted, handle.message

            def done() -> bool:
                snap = link.fresh_snapshot()  # each from its own (lossy) stream
                return (not snap.armed and snap.landed_state == "ON_GROUND"
                        and snap.mission_state == R.MISSION_STATE_COMPLETE)

            assert link.wait_until(done, 60.0, poll_s=0.02), (
                seen, link.fresh_snapshot(), link.recent_texts(60.0))
            assert ("AUTO", True) in seen
            snap = link.fresh_snapshot()
            assert snap.mission_seq == len(link.plan.items) - 1
            assert math.hypot(*snap.pos_ned[:2]) < 0.3 and abs(snap.pos_ned[2]) < 0.05
            stats = relay.stats()
            assert sum(s.dropped for s in stats) > 0.15 * sum(s.seen for s in stats)
        finally:
            link.stop()
            ap.stop()


# ---- hostile input, end to end --------------------------------------------------------
# (An unknown command answered UNSUPPORTED is in test_autopilot_process; the fuzzer
# (test_fuzz) also sends unknown commands by the thousand.)

POS_ONLY = 0b110111111000
VEL_ONLY = 0b110111000111


def serve_items(v: Piloted, items: list[MavItem], stop_after: int | None = None,
                conn=None) -> int | None:
    """Answer item requests until the final ACK (its type) or until item ``stop_after``
    has been sent (None)."""
    conn = conn or v.conn
    while True:
        msg = v.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 5.0)
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        it = items[msg.seq]
        conn.mav.mission_item_int_send(1, 1, it.seq, it.frame, it.command, it.current,
                                       it.autocontinue, it.param1, it.param2, it.param3,
                                       it.param4, it.x, it.y, it.z, 0)
        if stop_after is not None and msg.seq >= stop_after:
            return None


def downloaded(v: Piloted) -> list[MavItem]:
    return [decode_item(m) for m in v.download()]


def test_nan_and_inf_setpoints_change_nothing(tmp_path):
    v = Piloted(tmp_path)
    try:
        here = hover_at(v, 5.0)
        mav = v.conn.mav
        mav.set_position_target_local_ned_send(0, 1, 1, R.MAV_FRAME_LOCAL_NED, POS_ONLY,
                                               math.nan, 2.0, -5.0, 0, 0, 0, 0, 0, 0, 0, 0)
        v.wait("STATUSTEXT", 5.0, lambda m: "non-finite position" in m.text)
        mav.set_position_target_local_ned_send(0, 1, 1, R.MAV_FRAME_LOCAL_NED, VEL_ONLY,
                                               0, 0, 0, math.inf, 0, 0, 0, 0, 0, 0, 0)
        mav.set_position_target_global_int_send(0, 1, 1,
                                                R.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                                POS_ONLY, 473977420, 85455940, math.nan,
                                                0, 0, 0, 0, 0, 0, 0, 0)
        # the target the vehicle flies is the one it had: not a bit of it changed ...
        target = v.wait("POSITION_TARGET_LOCAL_NED")
        held = (target.x, target.y, target.z)
        assert math.dist(held, here) < 0.5
        worst = 0.0
        end = v.sim_s() + 5.0
        while v.sim_s() < end:
            t = v.wait("POSITION_TARGET_LOCAL_NED")
            assert (t.x, t.y, t.z) == held
            m = v.wait("LOCAL_POSITION_NED")
            worst = max(worst, math.dist((m.x, m.y, m.z), here))
        # ... and the vehicle holds it: its estimate moves by its noise alone (realistic
        # sensing: centimetres of jitter, a GPS error wandering by decimetres)
        assert worst < 0.3, worst
        assert v.mode_armed() == (GUIDED, True)
    finally:
        assert v.stop() == 0


def test_mission_protocol_refusals_and_wrong_targets_change_nothing(tmp_path):
    v = Piloted(tmp_path)
    try:
        items = square_items()
        assert v.upload(items) == R.MAV_MISSION_ACCEPTED
        mav = v.conn.mav
        mav.mission_request_int_send(1, 1, len(items) + 50, 0)
        assert v.wait("MISSION_ACK").type == R.MAV_MISSION_INVALID_SEQUENCE
        mav.mission_count_send(1, 1, 1001, 0)  # capacity is 1000
        assert v.wait("MISSION_ACK").type == R.MAV_MISSION_NO_SPACE
        speed = v.param("WPNAV_SPEED")
        # addressed to system 2 (or to component 7 of ours): nobody here must answer
        mav.command_long_send(2, 1, R.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        mav.command_long_send(1, 7, R.MAV_CMD_DO_SET_MODE, 0, 1, GUIDED, 0, 0, 0, 0, 0)
        mav.set_mode_send(2, R.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)
        mav.param_set_send(2, 1, b"WPNAV_SPEED", 300.0, R.MAV_PARAM_TYPE_REAL32)
        mav.mission_clear_all_send(2, 1, 0)
        mav.mission_count_send(1, 7, 3, 0)
        assert v.no_reply(("COMMAND_ACK", "MISSION_ACK", "MISSION_REQUEST_INT",
                           "MISSION_REQUEST"))
        assert v.no_reply(("PARAM_VALUE",), lambda m: m.param_id == "WPNAV_SPEED")
        assert v.param("WPNAV_SPEED") == speed
        assert v.mode_armed() == (0, False)  # STABILIZE, disarmed
        assert_same_items(downloaded(v), items)
    finally:
        assert v.stop() == 0


def test_second_ground_station_is_refused_without_corrupting_the_upload(tmp_path):
    v = Piloted(tmp_path)
    other = None
    try:
        items = square_items()
        v.conn.mav.mission_count_send(1, 1, len(items), 0)
        assert serve_items(v, items, stop_after=2) is None  # mid-way
        host, port = v.address
        other = mavutil.mavlink_connection(f"udpout:{host}:{port}", source_system=254,
                                           source_component=190, dialect="ardupilotmega")
        other.mav.mission_count_send(1, 1, 2, 0)
        ack = other.recv_match(type="MISSION_ACK", blocking=True, timeout=5.0)
        assert ack is not None and ack.type == R.MAV_MISSION_DENIED
        assert ack.target_system == 254
        other.mav.mission_clear_all_send(1, 1, 0)
        ack = other.recv_match(type="MISSION_ACK", blocking=True, timeout=5.0)
        assert ack is not None and ack.type == R.MAV_MISSION_DENIED
        assert serve_items(v, items) == R.MAV_MISSION_ACCEPTED  # the first one goes on
        assert_same_items(downloaded(v), items)
    finally:
        if other is not None:
            other.close()
        assert v.stop() == 0


def test_abandoned_upload_times_out_and_keeps_the_previous_mission(tmp_path):
    # Simulated-time link timeouts: the vehicle's 33 x 0.25 s give-up is 0.41 s of wall.
    v = Piloted(tmp_path, "--link-timeouts", "sim", heartbeat=False)
    try:
        items = square_items()
        assert v.upload(items) == R.MAV_MISSION_ACCEPTED
        other = mission_to_mav_items(lawnmower(3, 8), HOME, frame="local")
        v.conn.mav.mission_count_send(1, 1, len(other), 0)
        assert serve_items(v, other, stop_after=1) is None
        requests, first = 0, None
        while True:
            m = v.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 5.0)
            if m.get_type() == "MISSION_ACK":
                break
            if m.seq < 2:
                continue  # a retry that crossed our item on the way
            assert m.seq == 2
            requests += 1
            first = v.sim_s() if first is None else first
        assert m.type == R.MAV_MISSION_OPERATION_CANCELLED
        assert requests == MAX_RETRIES + 1  # the request, then every retry
        assert v.sim_s() - first == pytest.approx((MAX_RETRIES + 1) * RETRY_INTERVAL_S,
                                                  abs=0.3)
        assert_same_items(downloaded(v), items)
    finally:
        assert v.stop() == 0


# ---- failsafes, end to end ------------------------------------------------------------
# The third failsafe, a controller producing non-finite output, has no honest way in from
# outside: the parameter server refuses NaN/inf and out-of-range gains, and no in-range
# gain (0 or 10000 on any channel of either controller) makes the control laws non-finite
# (checked by hand: the worst extreme gains saturate the mixer instead).  It is tested at
# the vehicle level: test_vehicle.py::test_nonfinite_controller_output_levels_and_lands.


def test_gcs_heartbeat_loss_in_guided_returns_home_lands_and_disarms(tmp_path):
    v = Piloted(tmp_path, params="FS_GCS_TIMEOUT: 3\n")  # 3 missed 1 Hz heartbeats
    try:
        hover_at(v, 5.0)
        v.conn.mav.set_position_target_local_ned_send(0, 1, 1, R.MAV_FRAME_LOCAL_NED, POS_ONLY,
                                                      4.0, 3.0, -5.0, 0, 0, 0, 0, 0, 0, 0, 0)
        v.wait("LOCAL_POSITION_NED", 30.0, lambda m: math.dist((m.x, m.y, m.z), (4, 3, -5))
               < 0.1)
        v.heartbeat = False  # the ground station goes silent
        v.wait("STATUSTEXT", 5.0, lambda m: "Failsafe" in m.text)
        assert v.wait("HEARTBEAT").custom_mode == RTL
        v.wait("HEARTBEAT", 60.0, lambda m: not m.base_mode & R.MAV_MODE_FLAG_SAFETY_ARMED)
        x, y, z = v.wait("LOCAL_POSITION_NED") and v.pos()
        assert math.hypot(x, y) < 0.3 and abs(z) < 0.05
        assert "Landed, disarmed" in v.texts
    finally:
        assert v.stop() == 0


def test_offboard_target_loss_holds_position_after_the_timeout(tmp_path):
    """Velocity targets stream for 10 s (simulated), then stop: the vehicle follows the last
    one for GUID_TIMEOUT (1 s of link time, 5 s simulated at 5x) and then holds.  Windows
    are simulated time from the telemetry's time_boot_ms."""
    speedup = 5.0
    v = Piloted(tmp_path, speedup=speedup)
    try:
        hover_at(v, 5.0)
        end = v.sim_s() + 10.0
        while v.sim_s() < end:  # 0.5 m/s north at 20 Hz of wall, like an SDK
            v.conn.mav.set_position_target_local_ned_send(0, 1, 1, R.MAV_FRAME_LOCAL_NED,
                                                          VEL_ONLY, 0, 0, 0, 0.5, 0, 0, 0,
                                                          0, 0, 0, 0)
            v.recv(0.05)
        stop_sim, stop_x = v.sim_s(), v.pos()[0]
        track = []
        while v.sim_s() < stop_sim + 17.5:  # heartbeats go on
            m = v.wait("LOCAL_POSITION_NED")
            track.append((m.time_boot_ms / 1000.0 - stop_sim, m.x, m.y, m.z))
        moving = [x for t, x, *_ in track if t < 3.0]
        held = np.array([p for t, *p in track if t > 10.0])
        assert moving[-1] - stop_x > 0.5  # the target lives on for GUID_TIMEOUT
        drift = held[:, 0].mean() - stop_x
        assert 1.5 < drift < 4.0, drift  # ~0.5 m/s for ~1 s of link time, then stop
        assert np.abs(held - held.mean(axis=0)).max() < 0.1  # held for 7.5 s simulated
        assert v.mode_armed() == (GUIDED, True)
    finally:
        assert v.stop() == 0
