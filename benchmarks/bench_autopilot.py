"""Figures of the real-time vehicle process (`autopilot`), measured over loopback UDP.

Prints (no assertions):
- start-up: wall time from launch to the first HEARTBEAT;
- mission upload of N items (default 500) over loopback: wall time, COUNT to ACK;
- pacing at 1x over --duration s (default 60) while flying that mission: drift of
  simulated against wall time, and the 99th percentile / max lateness of
  LOCAL_POSITION_NED messages against their ideal wall time;
- CPU use of the process at 1x (from /proc/PID/stat), while flying;
- the highest sustained speedup with all default streams on, while flying (each
  candidate runs --sweep-s wall seconds; sustained = achieved >= 97 % of asked).

The receiver reads raw datagrams and decodes only the timestamps it needs, so that it
keeps up with ~10k messages/s.

    .venv/bin/python benchmarks/bench_autopilot.py [--duration 60] [--items 500]
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from autopilot.mission.codec import mission_to_mav_items  # noqa: E402
from autopilot.mission.items.takeoff import Takeoff  # noqa: E402
from autopilot.mission.items.waypoint import Waypoint  # noqa: E402
from autopilot.mission.model import Home, Mission  # noqa: E402
from gcs.cli.launch import stop  # noqa: E402

LOCAL_POSITION_NED_ID = 32
HEARTBEAT_ID = 0
SPEEDUPS = (10, 20, 50, 100, 150, 200, 300)
CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (s)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def grid_mission(n_items: int) -> Mission:
    """Take off, then n_items - 2 waypoints 1 m apart on a 10 m wide zigzag at 5 m."""
    wps = []
    for i in range(max(n_items - 2, 1)):
        row, col = divmod(i, 10)
        east = col if row % 2 == 0 else 9 - col
        wps.append(Waypoint(float(row % 10), float(east), 5.0))
    return Mission("bench", (Takeoff(5.0), *wps), speed_m_s=2.0)


class Link:
    """A loopback UDP endpoint the vehicle sends to (its --out), raw and fast."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.peer: tuple[str, int] | None = None

    def recv(self, timeout: float) -> bytes | None:
        self.sock.settimeout(timeout)
        try:
            data, addr = self.sock.recvfrom(4096)
        except TimeoutError:
            return None
        self.peer = addr
        return data

    @staticmethod
    def msg_id(data: bytes) -> int:
        return int.from_bytes(data[7:10], "little") if data and data[0] == 0xFD else -1

    def send(self, msg: mavlink2.MAVLink_message) -> None:
        assert self.peer is not None
        self.sock.sendto(msg.pack(self.mav), self.peer)

    def wait(self, kind: str, timeout: float, cond=lambda m: True):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            data = self.recv(max(0.01, end - time.monotonic()))
            if data is None:
                continue
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == kind and cond(m):
                    return m
        raise TimeoutError(f"no {kind} within {timeout} s")


def start(link: Link, speedup: float) -> tuple[subprocess.Popen, float]:
    """Launch the vehicle; returns the process and the seconds to its first HEARTBEAT."""
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "autopilot.cli", "--speedup", str(speedup),
                             "--out", f"udpout:127.0.0.1:{link.port}"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    while True:
        data = link.recv(120.0)
        if data is not None and link.msg_id(data) == HEARTBEAT_ID:
            return proc, time.monotonic() - t0


def upload(link: Link, items) -> float:
    """Upload MISSION_ITEM_INTs; wall seconds from MISSION_COUNT to MISSION_ACK."""
    t0 = time.monotonic()
    link.send(link.mav.mission_count_encode(1, 1, len(items), 0))
    while True:
        data = link.recv(5.0)
        if data is None:
            raise TimeoutError("mission upload stalled")
        for m in link.parser.parse_buffer(data) or []:
            kind = m.get_type()
            if kind == "MISSION_ACK":
                if m.type != 0:
                    raise RuntimeError(f"upload refused: {m.type}")
                return time.monotonic() - t0
            if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                it = items[m.seq]
                link.send(link.mav.mission_item_int_encode(
                    1, 1, it.seq, it.frame, it.command, it.current, it.autocontinue,
                    it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, 0))


def fly(link: Link) -> None:
    """Arm in AUTO: the uploaded mission starts."""
    link.send(link.mav.command_long_encode(1, 1, 176, 0, 1, 3, 0, 0, 0, 0, 0))
    link.wait("COMMAND_ACK", 5.0, lambda m: m.command == 176)
    link.send(link.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    link.wait("COMMAND_ACK", 5.0, lambda m: m.command == 400 and m.result == 0)


def sample(link: Link, seconds: float) -> tuple[np.ndarray, np.ndarray, int]:
    """(wall s, sim s) of every LOCAL_POSITION_NED for ``seconds``, and datagram count."""
    walls, sims, count = [], [], 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        data = link.recv(1.0)
        if data is None:
            continue
        count += 1
        if link.msg_id(data) == LOCAL_POSITION_NED_ID:
            walls.append(time.monotonic())
            sims.append(struct.unpack_from("<I", data, 10)[0] / 1000.0)
    return np.array(walls), np.array(sims), count


def pacing(speedup: float, duration: float, n_items: int) -> None:
    link = Link()
    proc, first_hb = start(link, speedup)
    try:
        items = mission_to_mav_items(grid_mission(n_items), Home())
        link.wait("LOCAL_POSITION_NED", 10.0, lambda m: m.time_boot_ms > 500)
        up_s = upload(link, items)
        print(f"start-up to first HEARTBEAT: {first_hb:.2f} s")
        print(f"mission upload, {len(items)} items over loopback: {up_s * 1000:.0f} ms "
              f"({up_s / len(items) * 1e6:.0f} us per item)")
        fly(link)
        cpu0, w0 = cpu_seconds(proc.pid), time.monotonic()
        walls, sims, count = sample(link, duration)
        cpu = (cpu_seconds(proc.pid) - cpu0) / (time.monotonic() - w0)
    finally:
        stop(proc, 10.0)
    wall_span, sim_span = walls[-1] - walls[0], sims[-1] - sims[0]
    drift = sim_span / speedup - wall_span
    late = (walls - walls[0]) - (sims - sims[0]) / speedup
    late -= late.min()
    print(f"pacing at {speedup:g}x over {wall_span:.1f} s wall while flying: drift "
          f"{drift * 1000:+.1f} ms ({drift / wall_span * 1e6:+.0f} ppm); message lateness "
          f"p50 {np.percentile(late, 50) * 1000:.1f} ms, p99 "
          f"{np.percentile(late, 99) * 1000:.1f} ms, max {late.max() * 1000:.1f} ms "
          f"({len(sims)} LOCAL_POSITION_NED, {count / wall_span:.0f} msgs/s)")
    print(f"CPU use at {speedup:g}x while flying: {cpu * 100:.1f} % of one core")


def sweep(seconds: float) -> None:
    best = 0.0
    print(f"speedup sweep, default streams, flying, {seconds:g} s wall each:")
    for asked in SPEEDUPS:
        link = Link()
        proc, _ = start(link, asked)
        try:
            link.wait("LOCAL_POSITION_NED", 10.0, lambda m: m.time_boot_ms > 500)
            upload(link, mission_to_mav_items(grid_mission(100), Home()))
            fly(link)
            cpu0, w0 = cpu_seconds(proc.pid), time.monotonic()
            walls, sims, count = sample(link, seconds)
            cpu = (cpu_seconds(proc.pid) - cpu0) / (time.monotonic() - w0)
        finally:
            stop(proc, 10.0)
        achieved = (sims[-1] - sims[0]) / (walls[-1] - walls[0])
        ok = achieved >= 0.97 * asked
        best = asked if ok else best
        print(f"  asked {asked:5g}x  achieved {achieved:6.1f}x  CPU {cpu * 100:5.1f} %  "
              f"{count / (walls[-1] - walls[0]):6.0f} msgs/s  {'sustained' if ok else 'NOT'}")
        if not ok:
            break
    print(f"highest sustained speedup: {best:g}x")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0, help="1x pacing run, wall s")
    p.add_argument("--items", type=int, default=500, help="mission size for the upload")
    p.add_argument("--sweep-s", type=float, default=5.0, help="wall s per sweep speedup")
    args = p.parse_args(argv)
    if not (args.duration > 1 and math.isfinite(args.duration)):
        p.error("--duration must be > 1 s")
    pacing(1.0, args.duration, args.items)
    sweep(args.sweep_s)
    return 0


if __name__ == "__main__":
    sys.exit(main())
