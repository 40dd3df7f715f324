"""Small I/O-free MAVLink services: TIMESYNC, PING, and a NAK-only FTP server.

Each handler is a pure function ``(msg, now_s, sim_time_ns, *, sysid, compid) ->
list[message]``; replies are addressed to the sender (send them back on the link the
request came from). ``handle_misc`` dispatches by type and returns None for other types.
"""

from __future__ import annotations

import struct
from types import MappingProxyType

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

Message = mavlink2.MAVLink_message

# MAVLink FTP (https://mavlink.io/en/services/ftp.html) payload header and codes.
# seq, session, opcode, size, req_opcode, burst_complete, padding, offset
FTP_HEADER = struct.Struct("<HBBBBBBI")
FTP_PAYLOAD_LEN = 251
FTP_OP_NONE = 0
FTP_OP_TERMINATE_SESSION = 1
FTP_OP_RESET_SESSIONS = 2
FTP_OP_LIST_DIRECTORY = 3
FTP_OP_OPEN_FILE_RO = 4
FTP_OP_READ_FILE = 5
FTP_OP_CREATE_FILE = 6
FTP_OP_WRITE_FILE = 7
FTP_OP_REMOVE_FILE = 8
FTP_OP_CREATE_DIRECTORY = 9
FTP_OP_REMOVE_DIRECTORY = 10
FTP_OP_OPEN_FILE_WO = 11
FTP_OP_TRUNCATE_FILE = 12
FTP_OP_RENAME = 13
FTP_OP_CALC_FILE_CRC32 = 14
FTP_OP_BURST_READ_FILE = 15
FTP_OP_ACK = 128
FTP_OP_NAK = 129
FTP_ERR_FAIL = 1
FTP_ERR_INVALID_SESSION = 4
FTP_ERR_UNKNOWN_COMMAND = 7
FTP_ERR_FILE_PROTECTED = 9
FTP_ERR_FILE_NOT_FOUND = 10

_SESSION_OPS = frozenset(
    {FTP_OP_TERMINATE_SESSION, FTP_OP_READ_FILE, FTP_OP_WRITE_FILE, FTP_OP_BURST_READ_FILE}
)
_PATH_READ_OPS = frozenset(
    {FTP_OP_LIST_DIRECTORY, FTP_OP_OPEN_FILE_RO, FTP_OP_REMOVE_FILE, FTP_OP_REMOVE_DIRECTORY,
     FTP_OP_TRUNCATE_FILE, FTP_OP_RENAME, FTP_OP_CALC_FILE_CRC32}
)
_PATH_WRITE_OPS = frozenset({FTP_OP_CREATE_FILE, FTP_OP_CREATE_DIRECTORY, FTP_OP_OPEN_FILE_WO})


def _timesync_has_targets() -> bool:
    return "target_system" in mavlink2.MAVLink_timesync_message.fieldnames


def handle_timesync(
    msg: Message, now_s: float, sim_time_ns: int, *, sysid: int = 1, compid: int = 1
) -> list[Message]:
    """Answer a TIMESYNC request (tc1 == 0) with tc1 = our time in ns and ts1 echoed.

    Responses (tc1 != 0) are ignored. If the dialect has TIMESYNC target fields, a
    request aimed at another system/component is ignored and the reply is addressed
    to the requester. A zero ``sim_time_ns`` is sent as 1 so the reply never looks
    like a request.
    """
    del now_s
    if msg.tc1 != 0:
        return []
    tc1 = max(int(sim_time_ns), 1)
    if _timesync_has_targets():
        if msg.target_system not in (0, sysid) or msg.target_component not in (0, compid):
            return []
        return [mavlink2.MAVLink_timesync_message(
            tc1, msg.ts1, msg.get_srcSystem(), msg.get_srcComponent()
        )]
    return [mavlink2.MAVLink_timesync_message(tc1, msg.ts1)]


def handle_ping(
    msg: Message, now_s: float, sim_time_ns: int, *, sysid: int = 1, compid: int = 1
) -> list[Message]:
    """Answer a PING request (targets 0/0) with the same time_usec and seq, aimed at the sender.

    A PING with non-zero targets is a response to someone's request and is ignored.
    """
    del now_s, sim_time_ns, sysid, compid
    if msg.target_system != 0 or msg.target_component != 0:
        return []
    return [mavlink2.MAVLink_ping_message(
        msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()
    )]


def ftp_error_for(opcode: int) -> int:
    """The NAK error code this vehicle (which has no file system) gives for an FTP opcode."""
    if opcode in _SESSION_OPS:
        return FTP_ERR_INVALID_SESSION
    if opcode in _PATH_READ_OPS:
        return FTP_ERR_FILE_NOT_FOUND
    if opcode in _PATH_WRITE_OPS:
        return FTP_ERR_FILE_PROTECTED
    return FTP_ERR_UNKNOWN_COMMAND


def ftp_reply_payload(request: bytes | list[int], opcode: int, error: int | None) -> list[int]:
    """A 251-byte FTP reply payload (ACK if ``error`` is None, else NAK with ``error``)."""
    seq, session, req_opcode = struct.unpack_from("<HBB", bytes(request[:4]))
    size = 0 if error is None else 1
    body = FTP_HEADER.pack((seq + 1) & 0xFFFF, session, opcode, size, req_opcode, 0, 0, 0)
    if error is not None:
        body += bytes([error])
    return list(body) + [0] * (FTP_PAYLOAD_LEN - len(body))


def handle_ftp(
    msg: Message, now_s: float, sim_time_ns: int, *, sysid: int = 1, compid: int = 1
) -> list[Message]:
    """Refuse MAVLink FTP so clients fall back (MAVProxy/QGC then use PARAM_REQUEST_LIST).

    Every request gets a NAK with seq+1, the request's session and req_opcode:
    FileNotFound for path reads (OpenFileRO of @PARAM/param.pck included),
    FileProtected for creates, InvalidSession for session ops, UnknownCommand otherwise.
    None and ResetSessions are ACKed, as the spec says they always succeed. Requests for
    another system/component, and replies (ACK/NAK opcodes), are ignored.
    """
    del now_s, sim_time_ns
    if msg.target_system not in (0, sysid) or msg.target_component not in (0, compid):
        return []
    payload = bytes(msg.payload)
    if len(payload) < FTP_HEADER.size:
        return []
    opcode = payload[3]
    if opcode in (FTP_OP_ACK, FTP_OP_NAK):
        return []
    if opcode in (FTP_OP_NONE, FTP_OP_RESET_SESSIONS):
        reply = ftp_reply_payload(payload, FTP_OP_ACK, None)
    else:
        reply = ftp_reply_payload(payload, FTP_OP_NAK, ftp_error_for(opcode))
    return [mavlink2.MAVLink_file_transfer_protocol_message(
        msg.target_network, msg.get_srcSystem(), msg.get_srcComponent(), reply
    )]


_HANDLERS = MappingProxyType({
    "TIMESYNC": handle_timesync,
    "PING": handle_ping,
    "FILE_TRANSFER_PROTOCOL": handle_ftp,
})
HANDLED_TYPES = frozenset(_HANDLERS)


def handle_misc(
    msg: Message, now_s: float, sim_time_ns: int, *, sysid: int = 1, compid: int = 1
) -> list[Message] | None:
    """Dispatch TIMESYNC / PING / FILE_TRANSFER_PROTOCOL; None for any other type."""
    handler = _HANDLERS.get(msg.get_type())
    if handler is None:
        return None
    return handler(msg, now_s, sim_time_ns, sysid=sysid, compid=compid)
