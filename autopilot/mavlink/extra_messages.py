"""MAVLink messages the vehicle sends that pymavlink's generated dialects lack.

pymavlink (2.4.x) generates no class for PROTOCOL_VERSION (id 300, common.xml), which
ground stations use for the MAVLink version handshake.  ``ProtocolVersionMessage``
encodes it like a generated class (``pack(mav)`` frames, signs and checksums it with
the message's CRC extra), so the transport sends it as any other message.  The classes
are not added to pymavlink's message map: a pymavlink receiver sees id 300 as
``UNKNOWN_300``; QGroundControl and the C library decode it.

``EXTRA_MESSAGES`` maps their ids to the classes (``streams.message_name`` uses it).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from types import MappingProxyType

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

MAVLINK_MSG_ID_PROTOCOL_VERSION = 300
PROTOCOL_VERSION_CRC_EXTRA = 217
"""CRC extra of PROTOCOL_VERSION's field list (common.xml; the C library's value)."""
HASH_LEN = 8


def _hash(value: Sequence[int] | bytes) -> tuple[int, ...]:
    out = tuple(int(b) for b in bytes(value)[:HASH_LEN])
    return out + (0,) * (HASH_LEN - len(out))


class ProtocolVersionMessage(mavlink2.MAVLink_message):
    """PROTOCOL_VERSION: MAVLink versions * 100 (200 is v2.0) and 8-byte git hashes."""

    id = MAVLINK_MSG_ID_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash",
                  "library_version_hash"]
    ordered_fieldnames = list(fieldnames)
    fieldtypes = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
    native_format = bytearray(b"<HHHBB")
    orders = [0, 1, 2, 3, 4]
    lengths = [1, 1, 1, HASH_LEN, HASH_LEN]
    array_lengths = [0, 0, 0, HASH_LEN, HASH_LEN]
    crc_extra = PROTOCOL_VERSION_CRC_EXTRA
    unpacker = struct.Struct(f"<HHH{HASH_LEN}B{HASH_LEN}B")
    instance_field = None
    instance_offset = -1

    def __init__(self, version: int, min_version: int, max_version: int,
                 spec_version_hash: Sequence[int] | bytes = b"",
                 library_version_hash: Sequence[int] | bytes = b"") -> None:
        super().__init__(self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field = self.instance_field
        self._instance_offset = self.instance_offset
        self.version = int(version)
        self.min_version = int(min_version)
        self.max_version = int(max_version)
        self.spec_version_hash = list(_hash(spec_version_hash))
        self.library_version_hash = list(_hash(library_version_hash))

    def pack(self, mav: mavlink2.MAVLink, force_mavlink1: bool = False) -> bytes:
        """The framed packet (MAVLink 2 only: the id does not fit a MAVLink 1 header)."""
        if force_mavlink1:
            raise ValueError("PROTOCOL_VERSION (id 300) has no MAVLink 1 form")
        payload = self.unpacker.pack(self.version, self.min_version, self.max_version,
                                     *self.spec_version_hash, *self.library_version_hash)
        return self._pack(mav, self.crc_extra, payload)


EXTRA_MESSAGES: Mapping[int, type[mavlink2.MAVLink_message]] = MappingProxyType({
    MAVLINK_MSG_ID_PROTOCOL_VERSION: ProtocolVersionMessage,
})
