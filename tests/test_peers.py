"""Who the vehicle talks to: telemetry only to HEARTBEAT senders, who expire and are capped.

``UdpLinks`` itself, on real loopback sockets, with the link clock given explicitly
(``receive(now_s)``), so expiry is exact and instant; waiting on conditions, never on
fixed sleeps.  The same rules in the real ``autopilot`` process:
tests/test_peers_process.py.
"""

from __future__ import annotations

import ipaddress
import logging
import select
import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.link.peers import PeerPolicy, PeerTable
from autopilot.link.transport import UdpLinks
from tests.support.raw_gcs import Raw, gcs_heartbeat, ping

KEY = bytes(range(32))


# ---- the transport, on the link clock -------------------------------------------------


def receive_until(links: UdpLinks, now_s: float, count: int = 1, timeout_s: float = 5.0):
    """Receive at link time ``now_s`` until ``count`` messages came (wall timeout only
    guards against a hang)."""
    got: list = []
    end = time.monotonic() + timeout_s
    while len(got) < count and time.monotonic() < end:
        select.select(links.filenos(), [], [], 0.05)
        got += links.receive(now_s)
    return got


@pytest.fixture
def vehicle_links():
    links = UdpLinks(["udpin:127.0.0.1:0"], sysid=1, compid=1)
    raws: list[Raw] = []

    def raw(key: bytes | None = None) -> Raw:
        r = Raw(key)
        raws.append(r)
        return r

    yield links, raw
    links.close()
    for r in raws:
        r.close()


def attitude(links: UdpLinks) -> mavlink2.MAVLink_message:
    return mavlink2.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0)


def reaches(links: UdpLinks, raw: Raw, peer) -> bool:
    """True if a broadcast ATTITUDE reaches ``raw``: broadcast, then send ``raw`` a
    direct HEARTBEAT as a marker and read up to it (loopback keeps the order)."""
    links.broadcast(attitude(links))
    assert links.send(peer, mavlink2.MAVLink_heartbeat_message(2, 3, 0, 0, 0, 3))
    got: list = []
    end = time.monotonic() + 5.0
    while not any(m.get_type() == "HEARTBEAT" for m in got) and time.monotonic() < end:
        select.select([raw.sock], [], [], 0.05)
        got += raw.drain()
    assert any(m.get_type() == "HEARTBEAT" for m in got), "the direct marker did not come"
    return any(m.get_type() == "ATTITUDE" for m in got)


def test_only_a_heartbeat_makes_a_telemetry_peer(vehicle_links):
    links, raw = vehicle_links
    addr = links.local_address(0)
    probe = raw()
    probe.send(ping(probe.mav), addr)
    ((peer, msg),) = receive_until(links, 100.0)
    assert msg.get_type() == "PARAM_REQUEST_READ"
    assert links.peers == () and not links.is_telemetry_peer(peer)
    assert not reaches(links, probe, peer)  # a contact: direct answers only
    probe.send(gcs_heartbeat(probe.mav), addr)
    assert receive_until(links, 101.0)[0][0] == peer
    assert links.peers == (peer,) and reaches(links, probe, peer)


def test_peers_expire_after_10_s_of_link_time(vehicle_links):
    links, raw = vehicle_links
    addr = links.local_address(0)
    probe, other = raw(), raw()
    probe.send(gcs_heartbeat(probe.mav), addr)
    ((peer, _),) = receive_until(links, 50.0)
    other.send(ping(other.mav), addr)
    ((contact, _),) = receive_until(links, 55.0)
    assert links.receive(60.0) == [] and links.peers == (peer,)  # 10 s: still a peer
    assert links.receive(60.001) == [] and links.peers == ()  # silent for more: gone
    assert links.stats.expired == 1
    with pytest.raises(KeyError):
        links.send(peer, attitude(links))
    links.send(contact, attitude(links))  # the contact heard at 55 s is kept until 65 s
    links.receive(65.5)
    with pytest.raises(KeyError):
        links.send(contact, attitude(links))


def test_with_signing_only_a_signed_heartbeat_makes_or_refreshes_a_peer():
    links = UdpLinks(["udpin:127.0.0.1:0"], signing_key=KEY)
    plain, signed = Raw(), Raw(KEY)
    try:
        addr = links.local_address(0)
        plain.send(gcs_heartbeat(plain.mav), addr)
        ((plain_peer, msg),) = receive_until(links, 0.0)
        assert not links.trusted(msg) and links.peers == ()
        assert not reaches(links, plain, plain_peer)
        signed.send(gcs_heartbeat(signed.mav), addr)
        ((peer, msg),) = receive_until(links, 1.0)
        assert links.trusted(msg) and links.peers == (peer,)
        # Unsigned traffic from the peer's own address does not keep it alive.
        spoof = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        signed.sock.sendto(gcs_heartbeat(spoof).pack(spoof), addr)
        assert len(receive_until(links, 10.5)) == 1
        assert links.peers == (peer,)
        links.receive(11.5)
        assert links.peers == ()  # heard (signed) at 1.0 s, expired after 11.0 s
    finally:
        links.close()
        plain.close()
        signed.close()


def test_the_peer_table_is_capped_at_16_and_the_17th_is_refused_once(vehicle_links, caplog):
    links, raw = vehicle_links
    addr = links.local_address(0)
    probes = [raw() for _ in range(18)]
    with caplog.at_level(logging.WARNING, logger="autopilot.link.transport"):
        for p in probes:
            p.send(gcs_heartbeat(p.mav), addr)
        got = receive_until(links, 0.0, count=18)
    assert len(got) == 18
    assert len(links.peers) == 16 and links.stats.peers_refused == 2
    refusals = [r for r in caplog.records if "telemetry peers already" in r.getMessage()]
    assert len(refusals) == 1  # logged once, counted always
    refused = [peer for peer, _ in got if peer not in links.peers]
    assert len(refused) == 2
    last = probes[[p.addr for p in probes].index(refused[0][1])]
    assert not reaches(links, last, refused[0])  # it still gets direct answers
    # One peer keeps heartbeating; the others fall silent and make room again.
    kept = links.peers[0]
    keep = probes[[p.addr for p in probes].index(kept[1])]
    keep.send(gcs_heartbeat(keep.mav), addr)
    receive_until(links, 5.0)
    assert links.receive(10.5) == [] and links.peers == (kept,)
    last.send(gcs_heartbeat(last.mav), addr)
    receive_until(links, 12.0)
    assert links.peers == (kept, refused[0])


def test_contacts_are_bounded_least_recently_heard_first():
    table: PeerTable[str] = PeerTable(PeerPolicy(max_peers=1, max_contacts=3))
    for i in range(5):
        assert table.heard(i, f"v{i}", float(i), heartbeat=False, trusted=True) == "contact"
    assert [table.get(i) for i in range(5)] == [None, None, "v2", "v3", "v4"]
    assert table.heard(2, "new", 5.0, heartbeat=True, trusted=True) == "new peer"
    assert table.get(2) == "v2" and table.is_telemetry(2)  # its encoder is kept
    assert table.heard(3, "x", 6.0, heartbeat=True, trusted=True) == "refused"
    assert table.refused == 1 and not table.is_telemetry(3)
    with pytest.raises(ValueError):
        PeerPolicy(ttl_s=0)


# ---- binding ----------------------------------------------------------------------------


def test_udpout_to_loopback_binds_loopback():
    with UdpLinks(["udpout:127.0.0.1:9", "udpin:127.0.0.1:0"]) as links:
        assert links.local_address(0)[0] == "127.0.0.1"
        assert links.local_address(1)[0] == "127.0.0.1"


def routable_address() -> str | None:
    """This host's address towards a documentation address (None without a route)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))
        except OSError:
            return None
        return s.getsockname()[0]


def test_udpout_elsewhere_binds_the_routing_interface_not_the_wildcard():
    local = routable_address()
    if local is None or ipaddress.ip_address(local).is_loopback:
        pytest.skip("no route off this host")
    with UdpLinks(["udpout:192.0.2.1:14550"]) as links:
        assert links.local_address(0)[0] == local != "0.0.0.0"


def test_udpin_wildcard_only_when_asked():
    with UdpLinks(["udpin:0.0.0.0:0"]) as links:
        assert links.local_address(0)[0] == "0.0.0.0"
