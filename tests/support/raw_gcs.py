"""A raw loopback MAVLink socket (as a GCS, sysid 255, optionally signed) and the two
messages the peer tests send with it: a GCS HEARTBEAT and a parameter read."""

from __future__ import annotations

import socket
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink2


def gcs_heartbeat(mav: mavlink2.MAVLink) -> mavlink2.MAVLink_message:
    return mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def ping(mav: mavlink2.MAVLink) -> mavlink2.MAVLink_message:
    return mav.param_request_read_encode(1, 1, b"WPNAV_SPEED", -1)


class Raw:
    """A loopback UDP socket speaking MAVLink (as a GCS, sysid 255), optionally signed."""

    def __init__(self, key: bytes | None = None, port: int = 0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:  # room for a busy machine's stalls: the vehicle streams ~1000 messages/s
            self.sock.setsockopt(socket.SOL_SOCKET, getattr(socket, "SO_RCVBUFFORCE", 33),
                                 1 << 22)
        except OSError:  # not root: as large as the system allows
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True

    @property
    def addr(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def send(self, msg: mavlink2.MAVLink_message, to: tuple[str, int]) -> None:
        self.sock.sendto(msg.pack(self.mav), to)

    def drain(self) -> list[mavlink2.MAVLink_message]:
        out = []
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                return out
            out += [m for m in self.parser.parse_buffer(data) or []
                    if m.get_type() != "BAD_DATA"]

    def close(self) -> None:
        self.sock.close()
