"""Who the vehicle talks to: telemetry only to HEARTBEAT senders, who expire and are capped.

Two levels, both on real loopback sockets, waiting on conditions, never on fixed sleeps:
- ``UdpLinks`` itself, with the link clock given explicitly (``receive(now_s)``), so
  expiry is exact and instant;
- the real ``autopilot`` process, with ``--link-timeouts sim`` so that its link clock is
  the simulated time stamped on its telemetry: a test reads the link time off the
  ``--out`` observer's ATTITUDE/LOCAL_POSITION_NED ``time_boot_ms``.
"""

from __future__ import annotations

import hashlib
import ipaddress
import logging
import os
import re
import select
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.cli.realtime import DEFAULT_MAX_CATCHUP_S
from autopilot.link.peers import PeerPolicy, PeerTable
from autopilot.link.transport import UdpLinks
from gcs.cli.launch import stop as stop_process

ROOT = Path(__file__).resolve().parent.parent
KEY = bytes(range(32))
TELEMETRY = {"ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "SYS_STATUS",
             "VFR_HUD", "HEARTBEAT", "BATTERY_STATUS", "EXTENDED_SYS_STATE"}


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


# ---- the real vehicle process --------------------------------------------------------


class Process:
    """``autopilot --speedup 10 --link-timeouts sim --out`` to an observer socket, listening
    on an ephemeral loopback port read off its start line."""

    SPEEDUP = 10.0

    def __init__(self, tmp_path: Path, *extra: str) -> None:
        self.observer = Raw()
        self.err = tmp_path / "autopilot.err"
        with self.err.open("w") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "autopilot.cli", "--speedup", str(self.SPEEDUP),
                 "--link-timeouts", "sim", "--out", f"udpout:127.0.0.1:{self.observer.addr[1]}",
                 "--listen", "udpin:127.0.0.1:0", *extra],
                cwd=ROOT, stdout=subprocess.PIPE, stderr=err, text=True,
                env=dict(os.environ, PYTHONUNBUFFERED="1"))
        line = self.proc.stdout.readline()
        found = re.search(r"listening on udpin:127\.0\.0\.1:(\d+)", line)
        assert found, (line, self.err.read_text())
        self.addr = ("127.0.0.1", int(found.group(1)))
        self.t_s = 0.0
        self.until(lambda _: self.t_s > 0.5, [])

    def until(self, done: Callable[[list[list]], bool], raws: list[Raw],
              timeout_s: float = 120.0) -> list[list]:
        """Read the observer (link time ``t_s``) and ``raws`` until ``done(got)``, where
        ``got[i]`` is what ``raws[i]`` received so far (a wall timeout only guards
        against a hang)."""
        got: list[list] = [[] for _ in raws]
        end = time.monotonic() + timeout_s
        socks = [self.observer.sock] + [r.sock for r in raws]
        while not done(got):
            assert time.monotonic() < end, "timed out"
            assert self.proc.poll() is None, self.err.read_text()
            select.select(socks, [], [], 0.2)
            for msg in self.observer.drain():
                stamp = getattr(msg, "time_boot_ms", None)
                if stamp is not None and msg.get_type() in TELEMETRY:
                    self.t_s = max(self.t_s, stamp / 1000.0)
            for i, r in enumerate(raws):
                got[i] += r.drain()
        return got

    def stop(self) -> str:
        stop_process(self.proc, 10.0)
        self.proc.stdout.close()
        self.observer.close()
        return self.err.read_text()


def stamp_s(msg) -> float | None:
    value = getattr(msg, "time_boot_ms", None)
    return None if value is None else value / 1000.0


def test_vehicle_replies_to_a_stranger_and_streams_only_to_heartbeat_senders(tmp_path):
    v = Process(tmp_path)
    probe = Raw()
    try:
        # 1. One non-HEARTBEAT packet from a new port: its answer and nothing else, 5 s.
        probe.send(ping(probe.mav), v.addr)
        t0 = v.t_s
        (got,) = v.until(lambda _: v.t_s >= t0 + 5.0, [probe])
        assert [(m.get_type(), m.param_id) for m in got] == [("PARAM_VALUE", "WPNAV_SPEED")]
        # 2. A HEARTBEAT from that port starts telemetry.
        probe.send(gcs_heartbeat(probe.mav), v.addr)
        (first,) = v.until(lambda got: any(stamp_s(m) is not None for m in got[0]), [probe],
                           30.0)
        start_s = min(s for m in first if (s := stamp_s(m)) is not None)
        # 3. 15 s of silence (link time) stops it, and not before 10 s have passed: the
        # peer was made at start_s or just before, and expires in the first pass after
        # 10 s (a pass is at most DEFAULT_MAX_CATCHUP_S of wall time, times the speedup).
        (later,) = v.until(lambda _: v.t_s >= start_s + 15.0, [probe])
        last_s = max(s for m in first + later if (s := stamp_s(m)) is not None)
        slack = DEFAULT_MAX_CATCHUP_S * Process.SPEEDUP + 0.1
        assert start_s + 9.9 < last_s <= start_s + 10.0 + slack, (start_s, last_s)
        t1 = v.t_s
        assert v.until(lambda _: v.t_s >= t1 + 1.0, [probe]) == [[]]
        assert v.proc.poll() is None
        check_loopback_only(v.proc.pid)
    finally:
        probe.close()
        summary = v.stop()
    assert v.proc.returncode == 0, summary


def test_signed_vehicle_ignores_an_unsigned_heartbeat(tmp_path):
    key_file = tmp_path / "key.txt"
    key_file.write_text("correct horse battery staple\n")
    key_file.chmod(0o600)
    key = hashlib.sha256(b"correct horse battery staple").digest()
    v = Process(tmp_path, "--signing-key-file", str(key_file))
    plain, signed = Raw(), Raw(key)
    try:
        plain.send(gcs_heartbeat(plain.mav), v.addr)
        t0 = v.t_s
        assert v.until(lambda _: v.t_s >= t0 + 5.0, [plain]) == [[]]  # nothing starts
        signed.send(gcs_heartbeat(signed.mav), v.addr)  # the control: this one does
        got = v.until(lambda got: any(m.get_type() == "ATTITUDE" for m in got[1]),
                      [plain, signed], 30.0)
        assert got[0] == [] and plain.drain() == []
    finally:
        plain.close()
        signed.close()
        summary = v.stop()
    assert v.proc.returncode == 0, summary


def check_loopback_only(pid: int) -> None:
    """Every UDP socket of process ``pid`` is bound to 127.0.0.1 (read from /proc)."""
    fd_dir = Path(f"/proc/{pid}/fd")
    if not fd_dir.is_dir():
        pytest.skip("no /proc to read sockets from")
    inodes = set()
    for fd in fd_dir.iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    bound = []
    for line in Path(f"/proc/{pid}/net/udp").read_text().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            ip_hex = fields[1].split(":")[0]
            bound.append(socket.inet_ntoa(bytes.fromhex(ip_hex)[::-1]))
    assert len(bound) == 2 and set(bound) == {"127.0.0.1"}, bound


# ---- --out and --listen -----------------------------------------------------------------


def test_listen_option_defaults_and_none():
    from autopilot.cli.options import OptionError
    from autopilot.cli.run import endpoints_from_args

    urls = [e.url for e in endpoints_from_args(None, None)]
    assert urls == ["udpout:127.0.0.1:14550", "udpout:127.0.0.1:14540",
                    "udpin:127.0.0.1:14560"]
    # --out replaces the whole default list (as before); --listen adds a listen socket.
    assert [e.url for e in endpoints_from_args(["udpout:127.0.0.1:9"], None)] == [
        "udpout:127.0.0.1:9"]
    assert [e.url for e in endpoints_from_args(["udpout:127.0.0.1:9"],
                                               ["udpin:0.0.0.0:5"])] == [
        "udpout:127.0.0.1:9", "udpin:0.0.0.0:5"]
    assert [e.mode for e in endpoints_from_args(None, ["none"])] == ["out", "out"]
    for listen, words in ((["udpout:127.0.0.1:5"], "want udpin"),
                          (["none", "udpin:127.0.0.1:5"], "cannot be combined"),
                          (["tcp:1:2"], "--listen: bad endpoint")):
        with pytest.raises(OptionError, match=words):
            endpoints_from_args(None, listen)
