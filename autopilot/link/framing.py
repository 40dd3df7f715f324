"""MAVLink 2 framing of pymavlink messages: the bytes ``msg.pack(mav)`` makes, cheaper.

pymavlink's ``MAVLink_message.pack`` (2.4.x) costs 2.5-4 us a message: a header object,
a per-byte Python loop that trims the payload's trailing zeros, a CRC object fed twice,
several bytearray copies; and ``UdpLinks`` packed each broadcast once per peer.  Here a
message is packed in two steps:

1. ``payload_of(msg)``: the message's full payload and CRC extra, made by the message
   class's own ``pack`` (so the field order, arrays and strings are pymavlink's by
   construction): its call to ``self._pack(mav, crc_extra, payload)`` is caught by an
   instance attribute that shadows ``_pack`` for that one call (about 0.3 us);
2. ``frame(...)``: header, payload trimmed as MAVLink 2 does (trailing zero bytes, at
   least one byte kept), CRC-16/MCRF4XX (X.25) over header and payload plus the CRC
   extra, computed in C by ``fastcrc`` (pymavlink's own dependency, and what pymavlink
   uses when it is installed; pure Python otherwise), and, with signing, pymavlink's
   signature: link id, 48-bit timestamp (10 us units), the first 6 bytes of
   SHA-256(key + packet); the shared signing state's timestamp then moves on by one.

``frame`` returns exactly ``msg.pack(mav)``'s bytes for the same seq, system, component
and signing state (``tests/test_fast_encode.py`` checks every message class of the
dialect against pymavlink's encoder, signed and unsigned).  ``record_packed`` leaves on
the message what pymavlink's ``pack`` leaves (``get_msgbuf()``, header, payload, CRC),
for callers that log what they sent.
"""

from __future__ import annotations

import hashlib
import struct
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

try:
    from fastcrc import crc16 as _fastcrc16

    _mcrf4xx = _fastcrc16.mcrf4xx
except ImportError:  # pragma: no cover - pymavlink installs fastcrc
    _mcrf4xx = None

Message = mavlink2.MAVLink_message

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_SIGN_HEAD = struct.Struct("<BQ")
MAVLINK2_STX = 253
IFLAG_SIGNED = mavlink2.MAVLINK_IFLAG_SIGNED


def crc_x25(data: bytes, crc_extra: int) -> int:
    """CRC-16/MCRF4XX of ``data`` followed by the byte ``crc_extra`` (MAVLink's checksum)."""
    if _mcrf4xx is not None:
        return _mcrf4xx(bytes((crc_extra,)), _mcrf4xx(data, 0xFFFF))
    crc = mavlink2.x25crc(data)  # pragma: no cover
    crc.accumulate(bytes((crc_extra,)))  # pragma: no cover
    return crc.crc  # pragma: no cover


def _catch(mav: Any, crc_extra: int, payload: bytes, force_mavlink1: bool = False) -> Any:
    del mav, force_mavlink1
    return crc_extra, payload


def payload_of(msg: Message) -> tuple[int, int, bytes]:
    """(message id, CRC extra, full untrimmed payload) of ``msg``, as its class's ``pack``
    makes the payload (see the module docstring)."""
    msg._pack = _catch  # type: ignore[method-assign]  # shadows the class's, one call
    try:
        crc_extra, payload = msg.pack(None)  # type: ignore[arg-type,misc]
    finally:
        del msg._pack
    return msg._header.msgId, crc_extra, payload


def trim(payload: bytes) -> bytes:
    """MAVLink 2 payload truncation: trailing zero bytes dropped, at least one kept."""
    return payload.rstrip(b"\x00") or payload[:1]


def frame(msg_id: int, crc_extra: int, payload: bytes, seq: int, sysid: int, compid: int,
          signing: mavlink2.MAVLinkSigning | None = None) -> bytes:
    """The MAVLink 2 packet of a trimmed ``payload`` (``trim``); signed (and the signing
    state's timestamp advanced by one) if ``signing`` is given."""
    flags = 0 if signing is None else IFLAG_SIGNED
    packet = _HEADER.pack(MAVLINK2_STX, len(payload), flags, 0, seq, sysid, compid,
                          msg_id & 0xFFFF, msg_id >> 16) + payload
    packet += _CRC.pack(crc_x25(packet[1:], crc_extra))
    if signing is None:
        return packet
    packet += _SIGN_HEAD.pack(signing.link_id, signing.timestamp)[:7]
    signing.timestamp += 1
    return packet + hashlib.sha256(signing.secret_key + packet).digest()[:6]


def record_packed(msg: Message, packet: bytes) -> None:
    """Leave on ``msg`` what pymavlink's ``pack`` leaves after packing ``packet``."""
    mlen = packet[1]
    header = msg._header
    header.mlen, header.incompat_flags, header.compat_flags = mlen, packet[2], packet[3]
    header.seq, header.srcSystem, header.srcComponent = packet[4], packet[5], packet[6]
    msg._payload = packet[10:10 + mlen]
    msg._crc = packet[10 + mlen] | (packet[11 + mlen] << 8)
    msg._msgbuf = bytearray(packet)
