"""A real `autopilot` vehicle process for the ground-station end-to-end tests."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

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

    def stop(self) -> None:
        if self.proc is not None:
            stop_process(self.proc, 5.0)
        self.proc = None
