"""TIMESYNC, PING and the NAK-only FTP handler, with scripted messages and fake time."""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.misc_handlers import (
    FTP_ERR_FILE_NOT_FOUND,
    FTP_ERR_INVALID_SESSION,
    FTP_ERR_UNKNOWN_COMMAND,
    FTP_OP_ACK,
    FTP_OP_NAK,
    FTP_OP_OPEN_FILE_RO,
    FTP_OP_READ_FILE,
    FTP_OP_RESET_SESSIONS,
    handle_misc,
)


def from_gcs(build):
    gcs = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    rx = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    (msg,) = rx.parse_buffer(build(gcs).pack(gcs))
    return msg


def ftp_request(opcode: int, seq: int = 41, session: int = 0, path: bytes = b"", target=(1, 1)):
    header = struct.pack("<HBBBBBBI", seq, session, opcode, len(path), 0, 0, 0, 0)
    payload = list(header + path) + [0] * (251 - len(header) - len(path))
    return from_gcs(lambda g: g.file_transfer_protocol_encode(0, target[0], target[1], payload))


def ftp_fields(reply):
    raw = bytes(reply.payload)
    seq, session, opcode, size, req_opcode, burst, _pad, offset = struct.unpack_from(
        "<HBBBBBBI", raw
    )
    return seq, session, opcode, size, req_opcode, raw[12]


def test_timesync_request_answered_with_our_time_and_echo():
    req = from_gcs(lambda g: g.timesync_encode(0, 123_456_789))
    (reply,) = handle_misc(req, 2.5, 2_500_000_000)
    assert reply.get_type() == "TIMESYNC"
    assert (reply.tc1, reply.ts1) == (2_500_000_000, 123_456_789)
    (at_boot,) = handle_misc(req, 0.0, 0)
    assert at_boot.tc1 != 0  # a zero tc1 would read as a request


def test_timesync_response_is_not_answered():
    resp = from_gcs(lambda g: g.timesync_encode(5, 7))
    assert handle_misc(resp, 1.0, 10) == []


def test_ping_request_answered_to_sender_with_same_seq_and_time():
    req = from_gcs(lambda g: g.ping_encode(987_654, 17, 0, 0))
    (reply,) = handle_misc(req, 1.0, 10)
    assert reply.get_type() == "PING"
    assert (reply.time_usec, reply.seq) == (987_654, 17)
    assert (reply.target_system, reply.target_component) == (255, 190)
    response = from_gcs(lambda g: g.ping_encode(1, 2, 1, 1))
    assert handle_misc(response, 1.0, 10) == []


def test_ftp_open_param_file_is_nakked_file_not_found():
    req = ftp_request(FTP_OP_OPEN_FILE_RO, seq=41, path=b"@PARAM/param.pck")
    (reply,) = handle_misc(req, 1.0, 10)
    assert reply.get_type() == "FILE_TRANSFER_PROTOCOL"
    assert (reply.target_system, reply.target_component) == (255, 190)
    assert ftp_fields(reply) == (42, 0, FTP_OP_NAK, 1, FTP_OP_OPEN_FILE_RO, FTP_ERR_FILE_NOT_FOUND)
    vehicle = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    (on_wire,) = mavlink2.MAVLink(None, 255, 190).parse_buffer(reply.pack(vehicle))
    assert ftp_fields(on_wire) == ftp_fields(reply)


def test_ftp_other_requests():
    (read,) = handle_misc(ftp_request(FTP_OP_READ_FILE, seq=65535, session=3), 1.0, 10)
    assert ftp_fields(read) == (0, 3, FTP_OP_NAK, 1, FTP_OP_READ_FILE, FTP_ERR_INVALID_SESSION)
    (odd,) = handle_misc(ftp_request(77), 1.0, 10)
    assert ftp_fields(odd)[2:] == (FTP_OP_NAK, 1, 77, FTP_ERR_UNKNOWN_COMMAND)
    (reset,) = handle_misc(ftp_request(FTP_OP_RESET_SESSIONS), 1.0, 10)
    assert ftp_fields(reset)[2:5] == (FTP_OP_ACK, 0, FTP_OP_RESET_SESSIONS)


def test_ftp_ignores_other_targets_and_replies():
    assert handle_misc(ftp_request(FTP_OP_OPEN_FILE_RO, target=(2, 1)), 1.0, 10) == []
    assert handle_misc(ftp_request(FTP_OP_OPEN_FILE_RO, target=(1, 9)), 1.0, 10) == []
    assert handle_misc(ftp_request(FTP_OP_NAK), 1.0, 10) == []


def test_other_messages_are_not_handled():
    hb = from_gcs(lambda g: g.heartbeat_encode(6, 8, 0, 0, 0))
    assert handle_misc(hb, 1.0, 10) is None
