"""Who the real ``autopilot`` process talks to, and where it binds and listens.

The process runs with ``--link-timeouts sim`` so that its link clock is the simulated
time stamped on its telemetry: a test reads the link time off the ``--out`` observer's
ATTITUDE/LOCAL_POSITION_NED ``time_boot_ms``; it waits on conditions, never on fixed
sleeps.
"""

from __future__ import annotations

import hashlib
import os
import re
import select
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from autopilot.cli.options import OptionError
from autopilot.cli.realtime import DEFAULT_MAX_CATCHUP_S
from autopilot.cli.run_endpoints import endpoints_from_args
from gcs.cli.launch import stop as stop_process
from tests.support.raw_gcs import Raw, gcs_heartbeat, ping

ROOT = Path(__file__).resolve().parent.parent
TELEMETRY = {"ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "SYS_STATUS",
             "VFR_HUD", "HEARTBEAT", "BATTERY_STATUS", "EXTENDED_SYS_STATE"}


class Process:
    """``autopilot --speedup 10 --link-timeouts sim --out`` to an observer socket, listening
    on an ephemeral loopback port read off its start line."""

    SPEEDUP = 10.0

    def __init__(self, tmp_path: Path, *extra: str) -> None:
        self.observer = Raw()
        self.err = tmp_path / "autopilot.err"
        with self.err.open("w") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "autopilot.cli", "--speedup", str(self.SPEEDUP),
                 "--link-timeouts", "sim", "--out", f"udpout:127.0.0.1:{self.observer.addr[1]}",
                 "--listen", "udpin:127.0.0.1:0", *extra],
                cwd=ROOT, stdout=subprocess.PIPE, stderr=err, text=True,
                env=dict(os.environ, PYTHONUNBUFFERED="1"))
        line = self.proc.stdout.readline()
        found = re.search(r"listening on udpin:127\.0\.0\.1:(\d+)", line)
        assert found, (line, self.err.read_text())
        self.addr = ("127.0.0.1", int(found.group(1)))
        self.t_s = 0.0
        self.until(lambda _: self.t_s > 0.5, [])

    def until(self, done: Callable[[list[list]], bool], raws: list[Raw],
              timeout_s: float = 120.0) -> list[list]:
        """Read the observer (link time ``t_s``) and ``raws`` until ``done(got)``, where
        ``got[i]`` is what ``raws[i]`` received so far (a wall timeout only guards
        against a hang)."""
        got: list[list] = [[] for _ in raws]
        end = time.monotonic() + timeout_s
        socks = [self.observer.sock] + [r.sock for r in raws]
        while not done(got):
            assert time.monotonic() < end, "timed out"
            assert self.proc.poll() is None, self.err.read_text()
            select.select(socks, [], [], 0.2)
            for msg in self.observer.drain():
                stamp = getattr(msg, "time_boot_ms", None)
                if stamp is not None and msg.get_type() in TELEMETRY:
                    self.t_s = max(self.t_s, stamp / 1000.0)
            for i, r in enumerate(raws):
                got[i] += r.drain()
        return got

    def stop(self) -> str:
        stop_process(self.proc, 10.0)
        self.proc.stdout.close()
        self.observer.close()
        return self.err.read_text()


def stamp_s(msg) -> float | None:
    value = getattr(msg, "time_boot_ms", None)
    return None if value is None else value / 1000.0


def test_vehicle_replies_to_a_stranger_and_streams_only_to_heartbeat_senders(tmp_path):
    v = Process(tmp_path)
    probe = Raw()
    try:
        # 1. One non-HEARTBEAT packet from a new port: its answer and nothing else, 5 s.
        probe.send(ping(probe.mav), v.addr)
        t0 = v.t_s
        (got,) = v.until(lambda _: v.t_s >= t0 + 5.0, [probe])
        assert [(m.get_type(), m.param_id) for m in got] == [("PARAM_VALUE", "WPNAV_SPEED")]
        # 2. A HEARTBEAT from that port starts telemetry.
        probe.send(gcs_heartbeat(probe.mav), v.addr)
        (first,) = v.until(lambda got: any(stamp_s(m) is not None for m in got[0]), [probe],
                           30.0)
        start_s = min(s for m in first if (s := stamp_s(m)) is not None)
        # 3. 15 s of silence (link time) stops it, and not before 10 s have passed: the
        # peer was made at start_s or just before, and expires in the first pass after
        # 10 s (a pass is at most DEFAULT_MAX_CATCHUP_S of wall time, times the speedup).
        (later,) = v.until(lambda _: v.t_s >= start_s + 15.0, [probe])
        last_s = max(s for m in first + later if (s := stamp_s(m)) is not None)
        slack = DEFAULT_MAX_CATCHUP_S * Process.SPEEDUP + 0.1
        assert start_s + 9.9 < last_s <= start_s + 10.0 + slack, (start_s, last_s)
        t1 = v.t_s
        assert v.until(lambda _: v.t_s >= t1 + 1.0, [probe]) == [[]]
        assert v.proc.poll() is None
        check_loopback_only(v.proc.pid)
    finally:
        probe.close()
        summary = v.stop()
    assert v.proc.returncode == 0, summary


def test_signed_vehicle_ignores_an_unsigned_heartbeat(tmp_path):
    key_file = tmp_path / "key.txt"
    key_file.write_text("correct horse battery staple\n")
    key_file.chmod(0o600)
    key = hashlib.sha256(b"correct horse battery staple").digest()
    v = Process(tmp_path, "--signing-key-file", str(key_file))
    plain, signed = Raw(), Raw(key)
    try:
        plain.send(gcs_heartbeat(plain.mav), v.addr)
        t0 = v.t_s
        assert v.until(lambda _: v.t_s >= t0 + 5.0, [plain]) == [[]]  # nothing starts
        signed.send(gcs_heartbeat(signed.mav), v.addr)  # the control: this one does
        got = v.until(lambda got: any(m.get_type() == "ATTITUDE" for m in got[1]),
                      [plain, signed], 30.0)
        assert got[0] == [] and plain.drain() == []
    finally:
        plain.close()
        signed.close()
        summary = v.stop()
    assert v.proc.returncode == 0, summary


def check_loopback_only(pid: int) -> None:
    """Every UDP socket of process ``pid`` is bound to 127.0.0.1 (read from /proc)."""
    fd_dir = Path(f"/proc/{pid}/fd")
    if not fd_dir.is_dir():
        pytest.skip("no /proc to read sockets from")
    inodes = set()
    for fd in fd_dir.iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    bound = []
    for line in Path(f"/proc/{pid}/net/udp").read_text().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            ip_hex = fields[1].split(":")[0]
            bound.append(socket.inet_ntoa(bytes.fromhex(ip_hex)[::-1]))
    assert len(bound) == 2 and set(bound) == {"127.0.0.1"}, bound


# ---- --out and --listen -----------------------------------------------------------------


def test_listen_option_defaults_and_none():
    urls = [e.url for e in endpoints_from_args(None, None)]
    assert urls == ["udpout:127.0.0.1:14550", "udpout:127.0.0.1:14540",
                    "udpin:127.0.0.1:14560"]
    # --out replaces the whole default list (as before); --listen adds a listen socket.
    assert [e.url for e in endpoints_from_args(["udpout:127.0.0.1:9"], None)] == [
        "udpout:127.0.0.1:9"]
    assert [e.url for e in endpoints_from_args(["udpout:127.0.0.1:9"],
                                               ["udpin:0.0.0.0:5"])] == [
        "udpout:127.0.0.1:9", "udpin:0.0.0.0:5"]
    assert [e.mode for e in endpoints_from_args(None, ["none"])] == ["out", "out"]
    for listen, words in ((["udpout:127.0.0.1:5"], "want udpin"),
                          (["none", "udpin:127.0.0.1:5"], "cannot be combined"),
                          (["tcp:1:2"], "--listen: bad endpoint")):
        with pytest.raises(OptionError, match=words):
            endpoints_from_args(None, listen)
