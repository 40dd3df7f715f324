"""UDP shell: endpoint URLs, loopback exchange, peer learning, signing, bad datagrams."""

from __future__ import annotations

import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.link.endpoints import Endpoint, parse_endpoint
from autopilot.link.transport import UdpLinks

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))


def heartbeat() -> mavlink2.MAVLink_message:
    return mavlink2.MAVLink_heartbeat_message(
        mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3
    )


def receive_until(links: UdpLinks, count: int = 1, timeout_s: float = 2.0):
    got = []
    deadline = time.monotonic() + timeout_s
    while len(got) < count and time.monotonic() < deadline:
        got.extend(links.receive())
        if len(got) < count:
            time.sleep(0.002)
    return got


@pytest.fixture
def closing():
    links: list[UdpLinks] = []

    def make(*args, **kwargs) -> UdpLinks:
        link = UdpLinks(*args, **kwargs)
        links.append(link)
        return link

    yield make
    for link in links:
        link.close()


# ---- URLs ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "url, expected",
    [
        ("udpout:127.0.0.1:14550", Endpoint("out", "127.0.0.1", 14550)),
        ("udpin:0.0.0.0:14551", Endpoint("in", "0.0.0.0", 14551)),
        ("udp:127.0.0.1:14552", Endpoint("in", "127.0.0.1", 14552)),
        ("UDPOUT:localhost:1", Endpoint("out", "localhost", 1)),
        ("udpin:127.0.0.1:0", Endpoint("in", "127.0.0.1", 0)),
    ],
)
def test_parse_endpoint(url, expected):
    assert parse_endpoint(url) == expected


@pytest.mark.parametrize(
    "url, fragment",
    [
        ("tcp:127.0.0.1:5760", "expected udpout"),
        ("127.0.0.1:14550", "expected udpout"),
        ("udpout:127.0.0.1", "missing HOST or PORT"),
        ("udpout::14550", "HOST"),
        ("udpout:127.0.0.1:abc", "not a number"),
        ("udpout:127.0.0.1:0", "1..65535"),
        ("udpin:127.0.0.1:70000", "0..65535"),
        ("udpout:[::1]:14550", "IPv6"),
        ("", "expected udpout"),
    ],
)
def test_bad_endpoint_urls(url, fragment):
    with pytest.raises(ValueError, match=fragment):
        parse_endpoint(url)


# ---- exchange --------------------------------------------------------------------------


def test_udpin_learns_peer_and_heartbeats_flow_both_ways(closing):
    vehicle = closing(["udpin:127.0.0.1:0"], sysid=1, compid=1)
    port = vehicle.local_address(0)[1]
    gcs = closing([f"udpout:127.0.0.1:{port}"], sysid=255, compid=190)
    assert vehicle.peers == ()

    assert gcs.broadcast(heartbeat()) == 1
    ((peer, msg),) = receive_until(vehicle)
    assert msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == 255
    assert vehicle.peers == (peer,)
    assert peer[1] == gcs.local_address(0)
    assert vehicle.trusted(msg)

    assert vehicle.broadcast(heartbeat()) == 1
    assert vehicle.send(peer, heartbeat())
    got = receive_until(gcs, count=2)
    assert [(m.get_type(), m.get_srcSystem(), m.get_srcComponent()) for _, m in got] == [
        ("HEARTBEAT", 1, 1),
        ("HEARTBEAT", 1, 1),
    ]
    assert [m.get_seq() for _, m in got] == [0, 1]  # one encoder per peer
    assert vehicle.stats.messages_sent == 2 and vehicle.stats.messages_received == 1
    assert vehicle.stats.bytes_received == gcs.stats.bytes_sent > 0


def test_udpout_reply_comes_back_and_peer_is_counted_once(closing):
    gcs = closing(["udpin:127.0.0.1:0"], sysid=255, compid=190)
    gcs_port = gcs.local_address(0)[1]
    vehicle = closing([f"udpout:127.0.0.1:{gcs_port}"])
    assert vehicle.peers == ((0, ("127.0.0.1", gcs_port)),)

    vehicle.broadcast(heartbeat())
    ((vehicle_peer, _),) = receive_until(gcs)
    gcs.send(vehicle_peer, heartbeat())
    ((peer, msg),) = receive_until(vehicle)
    assert msg.get_srcSystem() == 255
    assert vehicle.peers == (peer,)  # the reply came from the udpout address itself
    assert vehicle.broadcast(heartbeat()) == 1


def test_bind_conflict_is_a_clear_error(closing):
    first = closing(["udpin:127.0.0.1:0"])
    port = first.local_address(0)[1]
    with pytest.raises(OSError, match=f"udpin:127.0.0.1:{port}"):
        UdpLinks([f"udpin:127.0.0.1:{port}"])


# ---- signing ---------------------------------------------------------------------------


def test_signed_accepted_unsigned_flagged_bad_signature_dropped(closing):
    vehicle = closing(["udpin:127.0.0.1:0"], signing_key=KEY)
    url = f"udpout:127.0.0.1:{vehicle.local_address(0)[1]}"
    signed_gcs = closing([url], sysid=255, compid=190, signing_key=KEY)
    plain_gcs = closing([url], sysid=254, compid=190)
    wrong_gcs = closing([url], sysid=253, compid=190, signing_key=OTHER_KEY)

    signed_gcs.broadcast(heartbeat())
    ((_, signed),) = receive_until(vehicle)
    assert signed.get_srcSystem() == 255 and vehicle.trusted(signed)

    plain_gcs.broadcast(heartbeat())
    ((plain_peer, plain),) = receive_until(vehicle)
    assert plain.get_srcSystem() == 254 and not vehicle.trusted(plain)
    assert vehicle.stats.unsigned_received == 1

    wrong_gcs.broadcast(heartbeat())
    assert receive_until(vehicle, timeout_s=0.3) == []
    assert vehicle.stats.bad_signatures == 1
    # Only the signed HEARTBEAT made a telemetry peer: the unsigned one is a contact
    # (answered, never broadcast to) and the forger is not known at all.
    assert len(vehicle.peers) == 1 and plain_peer not in vehicle.peers

    # Replies are signed: the keyed GCS sees a good signature.
    vehicle.broadcast(heartbeat())
    ((_, reply),) = receive_until(signed_gcs)
    assert signed_gcs.trusted(reply)
    assert reply._header.incompat_flags & mavlink2.MAVLINK_IFLAG_SIGNED
    assert vehicle.send(plain_peer, heartbeat())  # a direct answer to the unsigned sender
    ((_, plain_reply),) = receive_until(plain_gcs)  # unkeyed pymavlink still decodes
    assert plain_reply.get_type() == "HEARTBEAT"


def test_replayed_signed_packet_is_dropped(closing):
    vehicle = closing(["udpin:127.0.0.1:0"], signing_key=KEY)
    addr = vehicle.local_address(0)
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    mav.signing.secret_key = KEY
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)
    packet = heartbeat().pack(mav)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        raw.sendto(packet, addr)
        assert len(receive_until(vehicle)) == 1
        raw.sendto(packet, addr)
        assert receive_until(vehicle, timeout_s=0.3) == []
    assert vehicle.stats.bad_signatures == 1


def test_forged_packet_with_a_future_timestamp_does_not_lock_out_the_real_sender(closing):
    # pymavlink records a stream's timestamp before it checks the signature: one forged
    # packet (anyone can write the header) with a far-future timestamp would otherwise
    # make every genuine packet of that system/component look replayed.
    vehicle = closing(["udpin:127.0.0.1:0"], signing_key=KEY)
    addr = vehicle.local_address(0)
    gcs = closing([f"udpout:127.0.0.1:{addr[1]}"], sysid=255, compid=190, signing_key=KEY)
    gcs.broadcast(heartbeat())
    assert len(receive_until(vehicle)) == 1
    forger = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    forger.signing.secret_key = OTHER_KEY
    forger.signing.sign_outgoing = True
    forger.signing.link_id = 0
    forger.signing.timestamp = int((time.time() + 365 * 86400 - 1420070400) * 100_000)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        raw.sendto(heartbeat().pack(forger), addr)
        assert receive_until(vehicle, timeout_s=0.3) == []
    assert vehicle.stats.bad_signatures == 1
    gcs.broadcast(heartbeat())  # the genuine sender, a moment later
    ((_, msg),) = receive_until(vehicle)
    assert vehicle.trusted(msg) and vehicle.stats.bad_signatures == 1


def test_bad_signing_key_length():
    with pytest.raises(ValueError, match="32 bytes"):
        UdpLinks(["udpin:127.0.0.1:0"], signing_key=b"short")


# ---- bad input -------------------------------------------------------------------------


def test_garbage_and_truncated_datagrams_are_counted_not_glued(closing):
    vehicle = closing(["udpin:127.0.0.1:0"])
    addr = vehicle.local_address(0)
    packet = heartbeat().pack(mavlink2.MAVLink(None, srcSystem=255, srcComponent=190))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        raw.sendto(b"\x00\x01garbage", addr)
        assert receive_until(vehicle, timeout_s=0.2) == []
        assert vehicle.peers == ()  # garbage does not make a peer
        raw.sendto(packet[:10], addr)  # truncated
        raw.sendto(packet, addr)
        got = receive_until(vehicle)
    assert [m.get_type() for _, m in got] == ["HEARTBEAT"]
    assert vehicle.stats.parse_errors >= 2
    assert vehicle.stats.datagrams_received == 3


def test_unknown_peer_and_closed_links(closing):
    vehicle = closing(["udpin:127.0.0.1:0"])
    with pytest.raises(KeyError):
        vehicle.send((0, ("127.0.0.1", 9)), heartbeat())
    vehicle.close()
    vehicle.close()
    with pytest.raises(RuntimeError):
        vehicle.receive()
