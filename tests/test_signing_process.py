"""MAVLink 2 signing end to end: the real `autopilot` process and the ground station's
headless commands with and without the key.  (That an unsigned arm is refused and a
signed one works is in test_autopilot_process.)"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.link.signing_key import load_signing_key
from tests.support.autopilot_process import ARM, GUIDED, ROOT, SET_MODE
from tests.support.gcs_vehicle import Autopilot, free_udp_port
from tests.support.piloted import Piloted

R = mavlink2

PASSPHRASE = "correct horse battery staple"


def write_key(path: Path, text: str) -> Path:
    """A key file as the README asks for it: one line, readable by its owner only."""
    path.write_text(text + "\n")
    path.chmod(0o600)
    return path


def test_replayed_and_forged_signed_commands_are_dropped(tmp_path):
    key_file = tmp_path / "key.txt"
    write_key(key_file, PASSPHRASE)
    v = Piloted(tmp_path, "--signing-key-file", str(key_file))
    try:
        v.conn.setup_signing(load_signing_key(key_file), sign_outgoing=True)
        assert v.command(SET_MODE, 1, GUIDED) == R.MAV_RESULT_ACCEPTED
        mav = v.conn.mav
        captured = mav.command_long_encode(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)
        v.conn.write(captured)
        assert v.wait("COMMAND_ACK", 5.0, lambda m: m.command == ARM).result == 0
        assert v.command(ARM, 0) == R.MAV_RESULT_ACCEPTED  # disarm, signed
        v.wait("HEARTBEAT", 5.0, lambda m: not m.base_mode & R.MAV_MODE_FLAG_SAFETY_ARMED)
        forged = bytearray(mav.command_long_encode(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)
                           .pack(mav))
        forged[-1] ^= 0xFF  # a fresh timestamp, a wrong signature
        for raw in (captured, captured, captured, bytes(forged)):
            v.conn.write(raw)
        assert v.no_reply(("COMMAND_ACK",))
        assert v.no_reply(("HEARTBEAT",), lambda m: m.base_mode & R.MAV_MODE_FLAG_SAFETY_ARMED)
        assert not v.mode_armed()[1]  # the first heartbeat after them
    finally:
        assert v.stop() == 0
    counts = v.summary()
    assert counts["bad_signatures"] == 4


def gcs_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gcs.cli.main", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def await_heartbeat(port: int, timeout_s: float = 120.0) -> None:
    """Until the vehicle sending to ``port`` heartbeats; the port is free again after."""
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", dialect="ardupilotmega")
    try:
        assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=timeout_s), "no vehicle"
    finally:
        conn.close()


def gcs_urls(port: int) -> tuple[list[str], list[str]]:
    """``--connect`` options for a GCS command that should connect (a generous bound; it
    returns as soon as it has) and for one that should give up: 2 s of a vehicle already
    heartbeating at 20 Hz of wall time."""
    url = ["--connect", f"udpin:127.0.0.1:{port}"]
    return [*url, "--connect-timeout", "60"], [*url, "--connect-timeout", "2"]


def one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert all(n in lines[0] for n in needles), lines[0]


def test_gcs_signing_key_file_errors_are_one_line(tmp_path):
    missing = tmp_path / "nope.key"
    short = tmp_path / "short.key"
    write_key(short, "ab" * 31 + "a")  # 63 hex digits
    square = str(ROOT / "missions" / "square.yaml")
    one_line_error(gcs_cli("upload", square, "--signing-key-file", str(missing)),
                   "--signing-key-file", "nope.key")
    one_line_error(gcs_cli("download", "--signing-key-file", str(short)), "63 digits")
    one_line_error(gcs_cli("--signing-key-file", str(missing), "--missions",
                           str(ROOT / "missions")), "no such signing key file")
    proc = subprocess.run([sys.executable, "-m", "gcs.cli.launch", "--signing-key-file",
                           str(missing), "--log-dir", str(tmp_path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    one_line_error(proc, "tricopter-sim: --signing-key-file")
    assert not list(tmp_path.glob("autopilot-*.log"))  # no vehicle started


@pytest.mark.slow
def test_gcs_signs_with_the_vehicles_key_and_only_then_is_obeyed(tmp_path):
    key_file = tmp_path / "key.hex"
    write_key(key_file, "5a" * 32)
    wrong = tmp_path / "wrong.hex"
    write_key(wrong, "a5" * 32)
    port = free_udp_port()
    ap = Autopilot(port, 20.0, tmp_path / "autopilot.log",
                   ("--signing-key-file", str(key_file))).start()
    try:
        await_heartbeat(port)
        url, give_up = gcs_urls(port)
        square = str(ROOT / "missions" / "square.yaml")
        up = gcs_cli("upload", square, *url, "--signing-key-file", str(key_file))
        assert up.returncode == 0, up.stderr
        assert "uploaded square" in up.stdout
        one_line_error(gcs_cli("upload", square, *url), "MAV_MISSION_DENIED")
        one_line_error(gcs_cli("upload", square, *give_up, "--signing-key-file", str(wrong)),
                       "bad signature")
    finally:
        ap.stop()
    log = (tmp_path / "autopilot.log").read_text()
    assert "signing on" in log


def test_launcher_gives_the_key_to_the_vehicle(tmp_path):
    key_file = tmp_path / "key.txt"
    write_key(key_file, PASSPHRASE)
    proc = subprocess.run(
        [sys.executable, "-m", "gcs.cli.launch", "--port", str(free_udp_port()), "--missions",
         str(tmp_path / "none"), "--log-dir", str(tmp_path), "--signing-key-file",
         str(key_file)], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "no such folder" in proc.stderr  # the GCS ran, and quit
    (log,) = tmp_path.glob("autopilot-*.log")
    assert "signing on" in log.read_text()


def test_keyed_gcs_ignores_an_unsigned_vehicle(tmp_path):
    """A GCS with a key does not take telemetry that nobody signed: against a vehicle
    without the key it hears no trusted heartbeat and says why, in one line."""
    key_file = tmp_path / "key.hex"
    write_key(key_file, "5a" * 32)
    port = free_udp_port()
    ap = Autopilot(port, 20.0, tmp_path / "autopilot.log").start()
    try:
        await_heartbeat(port)
        url, give_up = gcs_urls(port)
        square = str(ROOT / "missions" / "square.yaml")
        one_line_error(gcs_cli("upload", square, *give_up, "--signing-key-file",
                               str(key_file)), "unsigned messages")
        assert gcs_cli("upload", square, *url).returncode == 0  # unkeyed: fine
    finally:
        ap.stop()
