"""The fleet benchmark's ground-station side: the shared port it listens on, read as raw
datagrams whose MAVLink 2 headers are parsed with ``struct`` (fast enough for a whole
fleet's telemetry), and the SDK ports it holds open."""

from __future__ import annotations

import socket
import struct
import time
from dataclasses import dataclass, field

HEARTBEAT_ID, SYSTEM_TIME_ID = 0, 2
U32 = struct.Struct("<I")


@dataclass
class VehicleSeen:
    """What the listener knows of one sysid."""

    first_hb_s: float | None = None
    status: int = -1
    addr: tuple[str, int] | None = None
    heartbeats: int = 0  # in the window
    packets: int = 0  # in the window
    sim: list[tuple[float, float]] = field(default_factory=list)  # (wall s, sim s) in window


class Listener:
    """The shared ground-station port: raw datagrams, headers parsed with struct."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 64 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.seen: dict[int, VehicleSeen] = {}
        self.window = False
        self.datagrams = 0

    def pump(self, seconds: float) -> None:
        """Read everything that arrives for ``seconds`` (wall)."""
        end = time.monotonic() + seconds
        sock, seen = self.sock, self.seen
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            sock.settimeout(left)
            try:
                data, addr = sock.recvfrom(2048)
            except TimeoutError:
                return
            sock.setblocking(False)
            while True:  # drain without a syscall per timeout
                self._one(data, addr, seen)
                try:
                    data, addr = sock.recvfrom(2048)
                except BlockingIOError:
                    break

    def _one(self, data: bytes, addr: tuple[str, int], seen: dict[int, VehicleSeen]) -> None:
        self.datagrams += 1
        if len(data) < 12 or data[0] != 0xFD:
            return
        sysid = data[5]
        v = seen.get(sysid)
        if v is None:
            v = seen[sysid] = VehicleSeen()
        msgid = data[7] | data[8] << 8 | data[9] << 16
        window = self.window
        if window:
            v.packets += 1
        if msgid == HEARTBEAT_ID:
            now = time.monotonic()
            if v.first_hb_s is None:
                v.first_hb_s = now
            payload = data[10:10 + data[1]].ljust(9, b"\0")
            v.status = payload[7]
            v.addr = addr
            if window:
                v.heartbeats += 1
        elif msgid == SYSTEM_TIME_ID and window:
            payload = data[10:10 + data[1]].ljust(12, b"\0")
            v.sim.append((time.monotonic(), U32.unpack_from(payload, 8)[0] / 1000.0))

    def send(self, addr: tuple[str, int], packet: bytes) -> None:
        self.sock.sendto(packet, addr)

    def close(self) -> None:
        self.sock.close()


def sdk_sinks(count: int) -> tuple[int, list[socket.socket]]:
    """``count`` consecutive loopback UDP ports bound here (the vehicles' SDK ports)."""
    for base in range(41000, 60000, 257):
        socks: list[socket.socket] = []
        try:
            for i in range(count):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", base + i))
        except OSError:
            for s in socks:
                s.close()
            continue
        return base, socks
    raise RuntimeError("no free block of ports for the SDK endpoints")
