"""Telemetry logs (``.tlog``) in pymavlink's format: each record is an 8-byte big-endian
Unix timestamp in microseconds followed by one raw MAVLink packet.

``mavutil.mavlink_connection("flight.tlog")`` reads what ``TlogWriter`` writes (both
directions of the link are recorded, as MAVProxy does). ``read_tlog`` is a small reader
returning (wall time s, message) pairs without pymavlink's connection machinery.

``TlogWriter`` appends: an existing file is extended, never truncated (as MAVProxy's
``--append-log``; the default path has a timestamp, so each session normally starts a new
file).  A tlog is a stream of self-contained records, so it is the one file the project
writes that is appended to rather than written whole and renamed into place
(``autopilot.files``); a crash can cut only its last record, which ``read_tlog`` (and
pymavlink) skip.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path
from typing import BinaryIO

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

Message = mavlink2.MAVLink_message
_STAMP = struct.Struct(">Q")


def default_tlog_path(directory: str | Path = "logs", when: datetime | None = None) -> Path:
    """``logs/gcs-YYYYmmdd-HHMMSS.tlog`` (directory created on first write, not here)."""
    stamp = (when or datetime.now()).strftime("%Y%m%d-%H%M%S")
    return Path(directory) / f"gcs-{stamp}.tlog"


class TlogWriter:
    """Append packets to a .tlog file (created if missing, extended if present);
    ``write(packet, wall_s)`` with Unix seconds."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: BinaryIO | None = open(self.path, "ab")  # noqa: SIM115 - closed in close()
        self.records = 0

    def write(self, packet: bytes, wall_s: float) -> None:
        """Record one raw MAVLink packet received or sent at ``wall_s`` (Unix seconds)."""
        if self._file is None or not packet:
            return
        self._file.write(_STAMP.pack(max(0, int(wall_s * 1e6))) + bytes(packet))
        self.records += 1

    def write_message(self, msg: Message, wall_s: float) -> None:
        """Record a decoded or just-sent message (its packed buffer)."""
        buf = msg.get_msgbuf()
        if buf:
            self.write(bytes(buf), wall_s)

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        """Flush and close (idempotent)."""
        if self._file is not None:
            self._file.close()
            self._file = None


def read_tlog(path: str | Path) -> Iterator[tuple[float, Message]]:
    """(Unix time s, message) for every decodable record of a .tlog file, in order.

    Records that do not decode are skipped; a truncated last record ends the file.
    """
    data = Path(path).read_bytes()
    mav = mavlink2.MAVLink(None)
    mav.robust_parsing = True
    pos = 0
    while pos + _STAMP.size + 8 <= len(data):
        (usec,) = _STAMP.unpack_from(data, pos)
        pos += _STAMP.size
        length = _packet_length(data, pos)
        if length is None or pos + length > len(data):
            break
        packet = data[pos:pos + length]
        pos += length
        try:
            msgs = mav.parse_buffer(packet) or []
        except mavlink2.MAVError:
            continue
        for msg in msgs:
            if msg.get_type() != "BAD_DATA":
                yield usec / 1e6, msg


def _packet_length(data: bytes, pos: int) -> int | None:
    """Length of the MAVLink 1 or 2 packet starting at ``pos`` (None if no packet)."""
    magic = data[pos]
    if magic == mavlink2.PROTOCOL_MARKER_V2:
        signed = data[pos + 2] & mavlink2.MAVLINK_IFLAG_SIGNED
        return 10 + data[pos + 1] + 2 + (13 if signed else 0)
    if magic == mavlink2.PROTOCOL_MARKER_V1:
        return 6 + data[pos + 1] + 2
    return None
