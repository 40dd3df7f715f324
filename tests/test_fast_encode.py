"""The fast MAVLink 2 framing against pymavlink's own encoder (the oracle).

Every message class of the ardupilotmega dialect (and the vehicle's extra ones) is
filled with random field values and packed both ways, unsigned and signed, for several
sequence numbers and ids; then the whole send path (``UdpLinks.broadcast`` / ``send``
over loopback, one packet shared by peers on the same seq) is checked byte for byte
against pymavlink encoders kept per peer, and the vehicle's telemetry streams as built
by ``Telemetry`` against pymavlink's pack of the same message objects.
"""

from __future__ import annotations

import random
import socket

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.link.framing import frame, payload_of, record_packed, trim
from autopilot.link.transport import UdpLinks
from autopilot.mavlink.extra_messages import EXTRA_MESSAGES

KEY = bytes(range(32))
INT_RANGES = {
    "uint8_t": (0, 2**8 - 1), "int8_t": (-(2**7), 2**7 - 1),
    "uint16_t": (0, 2**16 - 1), "int16_t": (-(2**15), 2**15 - 1),
    "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1),
    "uint64_t": (0, 2**64 - 1), "int64_t": (-(2**63), 2**63 - 1),
    "uint8_t_mavlink_version": (0, 2**8 - 1),
}
CLASSES = sorted({**mavlink2.mavlink_map, **EXTRA_MESSAGES}.items())


def _value(kind: str, rng: random.Random, zero: bool) -> object:
    if kind in ("float", "double"):
        return 0.0 if zero else rng.uniform(-1e4, 1e4)
    lo, hi = INT_RANGES[kind]
    return 0 if zero else rng.randint(lo, hi)


def random_message(cls: type, rng: random.Random, zeros: float) -> mavlink2.MAVLink_message:
    """An instance of ``cls`` with random fields; ``zeros``: chance of a zero field (so
    trailing-zero trimming is exercised), 1.0 for an all-zero message."""
    args = []
    for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        length = cls.array_lengths[cls.ordered_fieldnames.index(name)]
        zero = rng.random() < zeros
        if kind == "char":
            n = 0 if zero else rng.randint(1, max(length, 1))
            args.append(bytes(rng.randint(32, 126) for _ in range(n)))
        elif length:
            args.append([_value(kind, rng, zero or rng.random() < zeros)
                         for _ in range(length)])
        else:
            args.append(_value(kind, rng, zero))
    return cls(*args)


def pymavlink_pack(msg, seq: int, sysid: int, compid: int,
                   signing: mavlink2.MAVLinkSigning | None = None) -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    if signing is not None:
        mav.signing = signing
    return msg.pack(mav)


def signing_state(timestamp: int, link_id: int = 7) -> mavlink2.MAVLinkSigning:
    s = mavlink2.MAVLinkSigning()
    s.secret_key, s.sign_outgoing, s.link_id, s.timestamp = KEY, True, link_id, timestamp
    return s


def fast_pack(msg, seq: int, sysid: int, compid: int,
              signing: mavlink2.MAVLinkSigning | None = None) -> bytes:
    msg_id, crc_extra, payload = payload_of(msg)
    return frame(msg_id, crc_extra, trim(payload), seq, sysid, compid, signing)


@pytest.mark.parametrize("msg_id, cls", CLASSES, ids=[c.msgname for _, c in CLASSES])
def test_every_message_class_packs_as_pymavlink(msg_id, cls):
    rng = random.Random(msg_id)
    for trial, zeros in enumerate((0.0, 0.3, 0.7, 1.0)):
        msg = random_message(cls, rng, zeros)
        seq, sysid, compid = (trial * 97) % 256, rng.randint(1, 255), rng.randint(0, 255)
        assert fast_pack(msg, seq, sysid, compid) == pymavlink_pack(msg, seq, sysid, compid)
        stamp = rng.randint(0, 2**48 - 2)
        ours, theirs = signing_state(stamp), signing_state(stamp)
        assert fast_pack(msg, seq, sysid, compid, ours) == \
            pymavlink_pack(msg, seq, sysid, compid, theirs)
        assert ours.timestamp == theirs.timestamp == stamp + 1


def test_payload_catcher_leaves_the_message_as_it_was():
    msg = mavlink2.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    payload_of(msg)
    assert "_pack" not in vars(msg)
    assert msg.pack(mavlink2.MAVLink(None, 1, 1))  # the class's own pack still works


def test_record_packed_leaves_what_pymavlink_pack_leaves():
    ours = mavlink2.MAVLink_vfr_hud_message(1.0, 2.0, 90, 40, 500.0, -0.5)
    theirs = mavlink2.MAVLink_vfr_hud_message(1.0, 2.0, 90, 40, 500.0, -0.5)
    packet = pymavlink_pack(theirs, 42, 3, 1)
    record_packed(ours, fast_pack(ours, 42, 3, 1))
    assert ours.get_msgbuf() == theirs.get_msgbuf() == bytearray(packet)
    assert ours.get_payload() == theirs.get_payload()
    assert ours.get_crc() == theirs.get_crc()
    assert ours.get_seq() == theirs.get_seq() == 42
    assert vars(ours.get_header()) == vars(theirs.get_header())


# ---- the send path -----------------------------------------------------------------------


def _listener() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(5.0)  # waits for the datagram, never for a fixed time
    return s


def _messages(rng: random.Random) -> list[mavlink2.MAVLink_message]:
    names = ("ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT",
             "SERVO_OUTPUT_RAW", "VFR_HUD", "STATUSTEXT", "HEARTBEAT", "BATTERY_STATUS")
    by_name = {c.msgname: c for c in mavlink2.mavlink_map.values()}
    return [random_message(by_name[n], rng, 0.3) for n in names for _ in range(3)]


@pytest.mark.parametrize("key", [None, KEY], ids=["unsigned", "signed"])
def test_broadcast_and_send_put_pymavlinks_bytes_on_the_wire(key):
    """Two udpout peers: broadcasts, a direct send to one (their seqs part), more
    broadcasts; each peer's datagrams equal a pymavlink encoder of its own."""
    rng = random.Random(5)
    a, b = _listener(), _listener()
    links = UdpLinks([f"udpout:127.0.0.1:{s.getsockname()[1]}" for s in (a, b)],
                     sysid=9, compid=1, signing_key=key, link_id=3)
    refs = {s: mavlink2.MAVLink(None, srcSystem=9, srcComponent=1) for s in (a, b)}
    peer_a, peer_b = links.peers
    try:
        plan = [(m, None) for m in _messages(rng)]
        plan.insert(4, (mavlink2.MAVLink_command_ack_message(400, 0, 0, 0, 255, 190), peer_a))
        for msg, to in plan:
            if to is None:
                assert links.broadcast(msg) == 2
                expect = (a, b)
            else:
                assert links.send(to, msg)
                expect = (a,)
            last = b""
            for sock in expect:
                data = sock.recv(4096)
                ref = refs[sock]
                if key is not None:  # the packet's own timestamp, as pymavlink signs it
                    ref.signing = signing_state(int.from_bytes(data[-12:-6], "little"), 3)
                assert data == msg.pack(ref)
                ref.seq = (ref.seq + 1) % 256
                last = data
            assert bytes(msg.get_msgbuf()) == last  # what the GCS's tlog records
        assert links.stats.messages_sent == 2 * len(plan) - 1
    finally:
        links.close()
        a.close()
        b.close()


def test_signed_broadcast_timestamps_increase_per_packet():
    a, b = _listener(), _listener()
    links = UdpLinks([f"udpout:127.0.0.1:{s.getsockname()[1]}" for s in (a, b)],
                     signing_key=KEY, clock=lambda: 1.7e9)
    try:
        stamps = []
        for _ in range(3):
            links.broadcast(mavlink2.MAVLink_system_time_message(0, 0))
            stamps += [int.from_bytes(s.recv(4096)[-12:-6], "little") for s in (a, b)]
        assert stamps == sorted(set(stamps))  # strictly increasing, none reused
    finally:
        links.close()
        a.close()
        b.close()


# ---- the vehicle's streams -------------------------------------------------------------


def test_vehicle_streams_pack_as_pymavlink():
    """Every message the vehicle's telemetry builds, on the ground and flying (motors,
    targets and velocities non-zero), frames to pymavlink's bytes."""
    from tests.support.vehicle_protocol_gcs import Gcs, hover

    g = Gcs()
    g.run(0.5)
    checked = set()
    for flying in (False, True):
        if flying:
            hover(g, 3.0)
        for seq, name in enumerate(g.proto.telemetry.names):
            msg = g.proto.telemetry.build(name)
            if msg is None:
                continue
            assert fast_pack(msg, seq, 1, 1) == pymavlink_pack(msg, seq, 1, 1), name
            checked.add(name)
    assert {"ATTITUDE", "SERVO_OUTPUT_RAW", "PROTOCOL_VERSION"} <= checked


def _receive_one(links: UdpLinks, now_s: float) -> list:
    """Wait (select, no sleep) until a datagram is there, then receive at link time now_s."""
    import select

    ready, _, _ = select.select(links.filenos(), [], [], 5.0)
    assert ready, "no datagram within 5 s"
    return links.receive(now_s)


def test_broadcast_reaches_new_peers_and_not_expired_ones():
    """The broadcast target list is kept between calls: a peer that heartbeats is added
    at once, one silent for the policy's ttl is dropped, a contact never gets it."""
    out = _listener()
    vehicle = UdpLinks([f"udpout:127.0.0.1:{out.getsockname()[1]}", "udpin:127.0.0.1:0"])
    port = vehicle.local_address(1)[1]
    gcs = UdpLinks([f"udpout:127.0.0.1:{port}"], sysid=255, compid=190)
    contact = UdpLinks([f"udpout:127.0.0.1:{port}"], sysid=254, compid=190)
    hb = mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_GCS, 8, 0, 0, 0, 3)
    try:
        assert vehicle.broadcast(hb) == 1  # the udpout endpoint only
        out.recv(4096)
        gcs.broadcast(hb)
        assert [m.get_srcSystem() for _, m in _receive_one(vehicle, 0.0)] == [255]
        contact.broadcast(mavlink2.MAVLink_ping_message(0, 0, 0, 0))
        assert [m.get_srcSystem() for _, m in _receive_one(vehicle, 1.0)] == [254]
        assert vehicle.broadcast(hb) == 2  # udpout and the new peer, not the contact
        out.recv(4096)
        gcs._socks[0].settimeout(5.0)
        assert gcs._socks[0].recv(4096)[5] == 1  # the vehicle's HEARTBEAT reached the GCS
        assert vehicle.receive(30.0) == []  # 30 s of link time: the peer expires
        assert vehicle.broadcast(hb) == 1
    finally:
        for links in (vehicle, gcs, contact):
            links.close()
        out.close()
