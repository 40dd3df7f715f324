"""The real `autopilot` process at --speedup 20, driven over UDP with pymavlink.

Each test starts its own process on a free loopback port (``--out udpout:...`` to a
socket the test owns) and stops it with SIGTERM, which must exit 0.
"""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from autopilot.flight import warmup  # noqa: E402
from autopilot.mission.codec import mission_to_mav_items  # noqa: E402
from autopilot.mission.mav_item import MavItem  # noqa: E402
from autopilot.mission.model import Home  # noqa: E402
from autopilot.mission.yaml_file import load_mission  # noqa: E402
from gcs.cli.launch import stop as stop_process  # noqa: E402
from tests.gcs_vehicle import free_udp_port  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SPEEDUP = 20.0
HOME = Home()
ARM, TAKEOFF, SET_MODE = 400, 22, 176
GUIDED, AUTO, LAND = 4, 3, 9


class Vehicle:
    """A running autopilot process and a pymavlink connection to it.

    Its stderr goes to ``tmp_path / "autopilot.err"`` (``stderr_text()``), so that a
    chatty process never blocks on a full pipe.
    """

    def __init__(self, tmp_path: Path, *extra: str, speedup: float = SPEEDUP) -> None:
        self.port = free_udp_port()
        self.speedup = speedup
        self.params_file = tmp_path / "params.yaml"
        self.stderr_path = tmp_path / "autopilot.err"
        env = dict(os.environ, MAVLINK20="1", PYTHONUNBUFFERED="1")
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}",
                                               source_system=255, source_component=190,
                                               dialect="ardupilotmega")
        # A busy test process reads in bursts: a big buffer keeps the 20x telemetry
        # stream from crowding out the replies it waits for (capped at rmem_max).
        self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        err = self.stderr_path.open("w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "autopilot.cli", "--speedup", str(speedup), "--out",
             f"udpout:127.0.0.1:{self.port}", "--params", str(self.params_file), *extra],
            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=err, text=True)
        err.close()  # the child has its own copy
        self.texts: list[str] = []
        self.reached: list[int] = []
        self.last: dict[str, object] = {}
        # It heartbeats BOOT while its kernels load (tests/test_first_start.py); 120 s
        # covers a compile on an empty cache.
        self.hb = self.wait("HEARTBEAT", 120.0,
                            lambda m: m.system_status != mavutil.mavlink.MAV_STATE_BOOT)
        self.wait("LOCAL_POSITION_NED", 10.0, lambda m: m.time_boot_ms >= 200)

    # -- receiving ------------------------------------------------------------------

    def _note(self, msg) -> None:
        kind = msg.get_type()
        self.last[kind] = msg
        if kind == "STATUSTEXT":
            self.texts.append(msg.text)
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.append(msg.seq)

    def recv(self, timeout: float = 0.1):
        msg = self.conn.recv_match(blocking=True, timeout=timeout)
        if msg is not None and msg.get_srcSystem() == 1:
            self._note(msg)
            return msg
        return None

    def wait(self, kind: str | tuple[str, ...], timeout: float = 10.0, cond=lambda m: True):
        kinds = (kind,) if isinstance(kind, str) else kind
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = self.recv(0.2)
            if msg is not None and msg.get_type() in kinds and cond(msg):
                return msg
            assert self.proc.poll() is None, self.stderr_text()
        raise AssertionError(f"no {kinds} within {timeout} s")

    def sim_s(self) -> float:
        return self.last["LOCAL_POSITION_NED"].time_boot_ms / 1000.0

    def wait_sim(self, seconds: float) -> None:
        """Let ``seconds`` of simulated time pass, reading telemetry meanwhile."""
        end = self.sim_s() + seconds
        # A hang bound, not a pace check: a loaded machine may run the loop far below
        # its speedup, and the test waits for simulated time, however long it takes.
        self.wait("LOCAL_POSITION_NED", seconds / self.speedup * 10 + 30,
                  lambda m: m.time_boot_ms / 1000.0 >= end)

    # -- sending --------------------------------------------------------------------

    def command(self, command: int, *params: float) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, command, 0, *p)
        return self.wait("COMMAND_ACK", 5.0, lambda m: m.command == command).result

    def takeoff(self, alt: float) -> None:
        assert self.command(SET_MODE, 1, GUIDED) == 0
        assert self.command(ARM, 1) == 0
        assert self.command(TAKEOFF, 0, 0, 0, math.nan, 0, 0, alt) == 0
        self.wait("LOCAL_POSITION_NED", 30.0, lambda m: abs(-m.z - alt) < 0.05)
        self.wait_sim(2.0)

    def upload(self, items: list[MavItem]) -> int:
        mav = self.conn.mav
        mav.mission_count_send(1, 1, len(items), 0)
        while True:
            msg = self.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 5.0)
            if msg.get_type() == "MISSION_ACK":
                return msg.type
            it = items[msg.seq]
            mav.mission_item_int_send(1, 1, it.seq, it.frame, it.command, it.current,
                                      it.autocontinue, it.param1, it.param2, it.param3,
                                      it.param4, it.x, it.y, it.z, 0)

    def download(self) -> list:
        mav = self.conn.mav
        mav.mission_request_list_send(1, 1, 0)
        count = self.wait("MISSION_COUNT", 5.0).count
        out = []
        for seq in range(count):
            mav.mission_request_int_send(1, 1, seq, 0)
            out.append(self.wait("MISSION_ITEM_INT", 5.0, lambda m, s=seq: m.seq == s))
        mav.mission_ack_send(1, 1, 0, 0)
        return out

    def param_set(self, name: str, value: float) -> float:
        self.conn.mav.param_set_send(1, 1, name.encode(), value,
                                     mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        return self.wait("PARAM_VALUE", 5.0, lambda m: m.param_id == name).param_value

    def stderr_text(self) -> str:
        return self.stderr_path.read_text() if self.stderr_path.exists() else ""

    def stop(self) -> int:
        stop_process(self.proc, 10.0)
        self.conn.close()
        return self.proc.returncode


@pytest.fixture
def vehicle(tmp_path):
    v = Vehicle(tmp_path)
    yield v
    assert v.stop() == 0


def square_items() -> list[MavItem]:
    return mission_to_mav_items(load_mission(ROOT / "missions" / "square.yaml"), HOME)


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
    gp = vehicle.wait("GLOBAL_POSITION_INT")
    assert gp.lat == round(HOME.lat_deg * 1e7) and gp.alt == 488000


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
    pos = vehicle.wait("LOCAL_POSITION_NED")
    assert math.hypot(pos.x, pos.y) < 0.3 and abs(pos.z) < 0.05  # last waypoint (0, 0)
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
    it (20-40 s)."""
    warmup.compile_entry("paper", "ibsm", "run")


def test_params_list_read_set_persist_and_switch_controller_in_flight(ibsm_in_cache, vehicle,
                                                                       tmp_path):
    mav = vehicle.conn.mav
    mav.param_request_list_send(1, 1)
    seen: dict[int, object] = {}
    count = None
    end = time.monotonic() + 20
    while (count is None or len(seen) < count) and time.monotonic() < end:
        m = vehicle.recv(0.5)
        if m is not None and m.get_type() == "PARAM_VALUE":
            count = m.param_count
            seen[m.param_index] = m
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
