"""The real `autopilot` process at --speedup 20, driven over UDP with pymavlink.

Each test starts its own process on a free loopback port (``--out udpout:...`` to a
socket the test owns) and stops it with SIGTERM, which must exit 0.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time

import pytest
import yaml

from autopilot.flight import warmup
from autopilot.mission.geo import global_to_local
from tests.support.autopilot_process import (
    ARM,
    AUTO,
    GUIDED,
    HOME,
    LAND,
    ROOT,
    SET_MODE,
    TAKEOFF,
    Vehicle,
    mavutil,
    square_items,
)
from tests.support.gcs_vehicle import free_udp_port


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, abs=1e-6)


def test_heartbeat_identity_and_start_line(vehicle):
    hb = vehicle.hb
    assert (hb.type, hb.autopilot, hb.custom_mode) == (15, 3, 0)
    assert hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.system_status == mavutil.mavlink.MAV_STATE_STANDBY
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    line = vehicle.proc.stdout.readline()
    assert line.startswith("autopilot:") and f"udpout:127.0.0.1:{vehicle.port}" in line
    home = vehicle.wait("HOME_POSITION")
    assert home.latitude == round(HOME.lat_deg * 1e7) and home.altitude == 488000
    gp = vehicle.wait("GLOBAL_POSITION_INT")   # the estimate (realistic sensing): near home
    assert abs(gp.lat - home.latitude) < 2e-5 * 1e7 and abs(gp.alt - 488000) < 1000


def test_mission_upload_download_fly_land_disarm(vehicle):
    items = square_items()
    assert all(it.frame in (2, 3) for it in items)  # global relative altitude
    assert vehicle.upload(items) == 0
    got = vehicle.download()
    assert len(got) == len(items)
    for it, m in zip(items, got, strict=True):
        assert (m.seq, m.frame, m.command, m.current, m.autocontinue, m.x, m.y) == \
            (it.seq, it.frame, it.command, it.current, it.autocontinue, it.x, it.y)
        for a, b in ((m.param1, it.param1), (m.param2, it.param2), (m.param3, it.param3),
                     (m.param4, it.param4), (m.z, it.z)):
            assert same(a, b)
    assert vehicle.command(ARM, 1) == 0
    assert vehicle.command(SET_MODE, 1, AUTO) == 0
    vehicle.wait("HEARTBEAT", 120.0,
                 lambda m: not m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    assert vehicle.reached == list(range(len(items)))
    sim = vehicle.wait("SIMSTATE")   # the truth: landed at the last waypoint (0, 0)
    north, east = global_to_local(sim.lat / 1e7, sim.lng / 1e7, HOME)
    assert math.hypot(north, east) < 0.3, (north, east)
    pos = vehicle.wait("LOCAL_POSITION_NED")   # the estimate: near the truth, on the ground
    assert math.hypot(pos.x - north, pos.y - east) < 1.0 and abs(pos.z) < 0.5, pos
    cur = vehicle.wait("MISSION_CURRENT")
    assert cur.mission_state == mavutil.mavlink.MISSION_STATE_COMPLETE
    assert "Landed, disarmed" in vehicle.texts


def test_guided_figure_eight_streamed_targets(vehicle):
    vehicle.takeoff(3.0)
    w = 0.025 * math.pi
    ax = ay = 3.0

    def curve(tau: float):
        pos = (ax * math.cos(w * tau), ay * math.sin(2 * w * tau), -3.0)
        vel = (-ax * w * math.sin(w * tau), 2 * ay * w * math.cos(2 * w * tau), 0.0)
        acc = (-ax * w * w * math.cos(w * tau), -4 * ay * w * w * math.sin(2 * w * tau), 0.0)
        return pos, vel, acc

    mav = vehicle.conn.mav
    mav.set_position_target_local_ned_send(0, 1, 1, 1, 0b110111111000, 3.0, 0.0, -3.0,
                                           0, 0, 0, 0, 0, 0, 0, 0)
    vehicle.wait("LOCAL_POSITION_NED", 30.0, lambda m: math.dist((m.x, m.y), (3, 0)) < 0.05)
    vehicle.wait_sim(3.0)
    t0 = vehicle.sim_s()
    errors = []
    next_send = t0
    while True:
        msg = vehicle.recv(1.0)
        if msg is None or msg.get_type() != "LOCAL_POSITION_NED":
            continue
        t = msg.time_boot_ms / 1000.0
        if t - t0 >= 80.0:
            break
        p, _v, _a = curve(t - t0)
        if t - t0 > 2.0:
            errors.append(math.dist((msg.x, msg.y, msg.z), p))
        if t >= next_send - 1e-6:  # 20 Hz of simulated time, aimed at "now"
            p, v, a = curve(t - t0)
            mav.set_position_target_local_ned_send(0, 1, 1, 1, 0b110000000000, *p, *v, *a,
                                                   0, 0)
            next_send += 0.05
    rms = math.sqrt(sum(e * e for e in errors) / len(errors))
    print(f"figure-eight rms {rms:.4f} m over {len(errors)} samples")
    assert len(errors) > 1000
    assert rms < 0.15, rms


@pytest.fixture
def ibsm_in_cache() -> None:
    """IBSM's closed loop in the disk cache before the vehicle starts, as after any first
    run: the vehicle's own background warm-up puts it there, but the suite turns that off
    for its vehicles and runs one warm-up of its own, which may not have reached this
    entry yet.  A switch to a kernel never compiled stops the loop while numba compiles
    it (20-90 s)."""
    warmup.compile_entry("paper", "ibsm", "sensed")  # the vehicle's default sensing


def test_params_list_read_set_persist_and_switch_controller_in_flight(ibsm_in_cache, vehicle,
                                                                       tmp_path):
    mav = vehicle.conn.mav
    mav.param_request_list_send(1, 1)
    seen: dict[int, object] = {}
    count = None
    end = time.monotonic() + 60
    quiet_since = time.monotonic()
    while (count is None or len(seen) < count) and time.monotonic() < end:
        m = vehicle.recv(0.5)
        if m is not None and m.get_type() == "PARAM_VALUE":
            count = m.param_count
            seen[m.param_index] = m
            quiet_since = time.monotonic()
        elif time.monotonic() - quiet_since > 2.0:   # a stalled list: ask for the gaps,
            if count is None:                         # as ground stations do
                mav.param_request_list_send(1, 1)
            else:
                for index in sorted(set(range(count)) - set(seen))[:20]:
                    mav.param_request_read_send(1, 1, b"", index)
            quiet_since = time.monotonic()
    assert count and sorted(seen) == list(range(count))
    names = {m.param_id: m.param_value for m in seen.values()}
    assert names["CTRL_TYPE"] == 0 and "IBSM_ROLL_LAM" in names and "PID_X_KP" in names
    mav.param_request_read_send(1, 1, b"WPNAV_SPEED", -1)
    assert vehicle.wait("PARAM_VALUE", 5, lambda m: m.param_id == "WPNAV_SPEED").param_value \
        == 100.0
    index = next(i for i, m in seen.items() if m.param_id == "PID_Z_KD")
    mav.param_request_read_send(1, 1, b"", index)
    assert vehicle.wait("PARAM_VALUE", 5, lambda m: m.param_index == index).param_id \
        == "PID_Z_KD"
    assert vehicle.param_set("WPNAV_SPEED", 150.0) == 150.0
    vehicle.takeoff(3.0)
    here = vehicle.last["LOCAL_POSITION_NED"]
    assert vehicle.param_set("CTRL_TYPE", 1) == 1
    worst = 0.0
    end = vehicle.sim_s() + 10.0
    while vehicle.sim_s() < end:
        m = vehicle.wait("LOCAL_POSITION_NED")
        worst = max(worst, math.dist((m.x, m.y, m.z), (here.x, here.y, here.z)))
    print(f"controller switch worst deviation {worst:.4f} m")
    assert worst < 0.2, worst
    saved = yaml.safe_load(vehicle.params_file.read_text())
    assert saved["CTRL_TYPE"] == 1 and saved["WPNAV_SPEED"] == 150
    assert vehicle.command(ARM, 0) == mavutil.mavlink.MAV_RESULT_DENIED  # flying


def test_refused_commands_get_the_right_ack(vehicle):
    R = mavutil.mavlink
    assert vehicle.command(31000) == R.MAV_RESULT_UNSUPPORTED
    assert vehicle.command(TAKEOFF, 0, 0, 0, 0, 0, 0, 5.0) == R.MAV_RESULT_DENIED  # STABILIZE
    assert vehicle.command(SET_MODE, 1, 42) == R.MAV_RESULT_DENIED
    assert vehicle.command(SET_MODE, 1, AUTO) == R.MAV_RESULT_DENIED  # no mission
    assert vehicle.command(SET_MODE, 1, LAND) == R.MAV_RESULT_ACCEPTED
    assert vehicle.command(ARM, 1) == R.MAV_RESULT_DENIED  # LAND is not armable
    assert vehicle.command(SET_MODE, 1, GUIDED) == R.MAV_RESULT_ACCEPTED
    assert vehicle.command(TAKEOFF, 0, 0, 0, 0, 0, 0, math.nan) == R.MAV_RESULT_DENIED
    assert vehicle.command(TAKEOFF, 0, 0, 0, 0, 0, 0, 5.0) == R.MAV_RESULT_DENIED  # disarmed
    vehicle.wait_sim(1.0)
    assert any("PreArm" in t for t in vehicle.texts)
    assert any("not armed" in t for t in vehicle.texts)


def test_corrupt_params_file_is_a_clear_start_up_error(tmp_path):
    bad = tmp_path / "params.yaml"
    bad.write_text("CTRL_TYPE: [1, 2\n")
    res = subprocess.run([sys.executable, "-m", "autopilot.cli", "--params", str(bad),
                          "--out", f"udpout:127.0.0.1:{free_udp_port()}"],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert "params" in res.stderr and str(bad) in res.stderr


def test_signing_refuses_unsigned_commands_and_accepts_signed_ones(tmp_path):
    import hashlib

    key_file = tmp_path / "key.txt"
    key_file.write_text("correct horse battery staple\n")
    key_file.chmod(0o600)  # a key file open to others is refused
    v = Vehicle(tmp_path, "--signing-key-file", str(key_file))
    try:
        R = mavutil.mavlink
        assert v.hb._signed is False  # no key here yet: pymavlink cannot check it
        assert v.command(SET_MODE, 1, GUIDED) == R.MAV_RESULT_DENIED  # unsigned
        assert v.command(ARM, 1) == R.MAV_RESULT_DENIED
        key = hashlib.sha256(b"correct horse battery staple").digest()
        v.conn.setup_signing(key, sign_outgoing=True)
        assert v.command(SET_MODE, 1, GUIDED) == R.MAV_RESULT_ACCEPTED
        assert v.command(ARM, 1) == R.MAV_RESULT_ACCEPTED
        hb = v.wait("HEARTBEAT", 5.0, lambda m: m.base_mode & R.MAV_MODE_FLAG_SAFETY_ARMED)
        assert hb._signed  # the vehicle signs what it sends
    finally:
        assert v.stop() == 0


def test_params_file_is_restored_but_explicit_options_win(tmp_path):
    (tmp_path / "params.yaml").write_text("CTRL_TYPE: 0\nWPNAV_SPEED: 175\nPID_X_KP: 5.5\n")
    v = Vehicle(tmp_path, "--controller", "ibsm")
    try:
        mav = v.conn.mav
        for name, want in (("CTRL_TYPE", 1.0), ("WPNAV_SPEED", 175.0), ("PID_X_KP", 5.5)):
            mav.param_request_read_send(1, 1, name.encode(), -1)
            got = v.wait("PARAM_VALUE", 5.0, lambda m, n=name: m.param_id == n).param_value
            assert got == pytest.approx(want), name
    finally:
        assert v.stop() == 0
