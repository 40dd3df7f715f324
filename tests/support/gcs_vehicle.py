"""A real `autopilot` vehicle process for the ground-station end-to-end tests."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.cli.launch import stop as stop_process

ROOT = Path(__file__).resolve().parents[2]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_port_range(n: int) -> int:
    """The first of ``n`` consecutive free loopback UDP ports."""
    for _ in range(100):
        base = free_udp_port()
        if base + n > 65535:
            continue
        socks = []
        try:
            for i in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", base + i))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise AssertionError("no free range of ports")


class Autopilot:
    """`autopilot --speedup N --out udpout:127.0.0.1:PORT [EXTRA...]` as a child process."""

    def __init__(self, port: int, speedup: float = 20.0, log: Path | None = None,
                 extra: tuple[str, ...] = ()) -> None:
        self.port, self.speedup, self.log = port, speedup, log
        self.extra = tuple(extra)
        self.proc: subprocess.Popen | None = None

    def start(self) -> Autopilot:
        out = open(self.log, "ab") if self.log else subprocess.DEVNULL  # noqa: SIM115
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "autopilot.cli", "--speedup", str(self.speedup),
             "--out", f"udpout:127.0.0.1:{self.port}", *self.extra],
            cwd=ROOT, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        return self

    def start_ready(self, sysids: tuple[int, ...] = (1,), timeout_s: float = 300.0
                    ) -> Autopilot:
        """``start``, then wait until every one of ``sysids`` is out of BOOT (its kernels
        loaded: a cold cache compiles them first) and has sent HOME_POSITION, listening
        on the port the ground station will use, before anything is timed."""
        self.start()
        waiting_boot, waiting_home = set(sysids), set(sysids)
        parser = mavlink2.MAVLink(None)
        end = time.monotonic() + timeout_s
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.bind(("127.0.0.1", self.port))
            sock.settimeout(0.5)
            while waiting_boot or waiting_home:
                assert self.proc is not None and self.proc.poll() is None, "autopilot exited"
                if time.monotonic() > end:
                    raise AssertionError(f"sysids {sorted(waiting_boot | waiting_home)} not "
                                         f"ready within {timeout_s} s")
                try:
                    data = sock.recv(65536)
                except TimeoutError:
                    continue
                for msg in parser.parse_buffer(data) or []:
                    src = msg.get_srcSystem()
                    kind = msg.get_type()
                    if kind == "HEARTBEAT" and msg.system_status != mavlink2.MAV_STATE_BOOT:
                        waiting_boot.discard(src)
                    elif kind == "HOME_POSITION":
                        waiting_home.discard(src)
        return self

    def stop(self) -> None:
        if self.proc is not None:
            stop_process(self.proc, 5.0)
        self.proc = None
