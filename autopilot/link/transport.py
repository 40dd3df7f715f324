"""The thin UDP shell: pymavlink-style endpoints, non-blocking sockets, optional signing.

This is the only MAVLink module that does socket I/O (and, for signing timestamps,
reads the wall clock through an injectable ``clock``). Everything it returns is a
decoded pymavlink message; the vehicle's protocol handlers decide what to answer.  Who
gets telemetry and who only replies (``autopilot.link.peers``), per-peer sequence
numbers, binding and signing (``autopilot.link.signing``): docs/link.md.
"""

from __future__ import annotations

import ipaddress
import logging
import socket
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.link.endpoints import Address, Endpoint, parse_endpoint, resolve, source_ip
from autopilot.link.framing import frame, payload_of, record_packed, trim
from autopilot.link.peers import PeerPolicy, PeerTable
from autopilot.link.signing import LinkSigning

__all__ = ["LinkStats", "Message", "Peer", "UdpLinks"]

Message = mavlink2.MAVLink_message
Peer = tuple[int, Address]

MAX_DATAGRAM = 65535


@dataclass
class LinkStats:
    """Traffic counters for one UdpLinks (all peers together)."""

    datagrams_received: int = 0
    bytes_received: int = 0
    messages_received: int = 0
    parse_errors: int = 0
    unknown_messages: int = 0
    unsigned_received: int = 0
    bad_signatures: int = 0
    messages_sent: int = 0
    bytes_sent: int = 0
    send_errors: int = 0
    peers_refused: int = 0  # trusted HEARTBEATs refused because the peer table was full
    expired: int = 0  # peers and contacts dropped after PeerPolicy.ttl_s of silence


class UdpLinks:
    """Non-blocking UDP links for one MAVLink component (docs/link.md).

    ``endpoints`` are Endpoint objects or URLs. ``clock`` (Unix seconds) only feeds
    the signing timestamp; ``link_clock`` (s) is the peers' clock when ``receive`` is
    called without ``now_s``. ``max_datagrams`` bounds the work of one ``receive`` call
    per socket. ``peer_policy``: peer expiry and table sizes.
    """

    def __init__(
        self,
        endpoints: Iterable[Endpoint | str],
        sysid: int = 1,
        compid: int = 1,
        signing_key: bytes | None = None,
        link_id: int = 0,
        clock: Callable[[], float] = time.time,
        max_datagrams: int = 1000,
        peer_policy: PeerPolicy | None = None,
        link_clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.endpoints: tuple[Endpoint, ...] = tuple(
            e if isinstance(e, Endpoint) else parse_endpoint(e) for e in endpoints
        )
        if not self.endpoints:
            raise ValueError("at least one endpoint is needed")
        self.sysid = sysid
        self.compid = compid
        self.stats = LinkStats()
        self._link_clock = link_clock
        self._max_datagrams = max_datagrams
        self._signing = (None if signing_key is None
                         else LinkSigning(signing_key, link_id, clock))
        self._socks: list[socket.socket] = []
        self._table: PeerTable[mavlink2.MAVLink] = PeerTable(peer_policy)
        self._targets: list[tuple[Peer, mavlink2.MAVLink]] | None = None  # broadcast's
        self._refusal_logged = False
        self._closed = False
        try:
            for index, endpoint in enumerate(self.endpoints):
                self._open(index, endpoint)
        except BaseException:
            self.close()
            raise

    # ---- setup ---------------------------------------------------------------------

    def _open(self, index: int, endpoint: Endpoint) -> None:
        addr = resolve(endpoint.host, endpoint.port, endpoint.url)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socks.append(sock)
        sock.setblocking(False)
        if endpoint.mode == "in":
            try:
                sock.bind(addr)
            except OSError as exc:
                raise OSError(exc.errno, f"{endpoint.url}: cannot bind {addr}: {exc.strerror}") \
                    from exc
            return
        if ipaddress.ip_address(addr[0]).is_loopback:
            local = "127.0.0.1"  # stay on loopback; replies come back here
        else:
            local = source_ip(addr, endpoint.url)  # that interface only, not 0.0.0.0
        sock.bind((local, 0))
        self._table.add_fixed((index, addr), self._new_mav())
        self._targets = None

    def _new_mav(self) -> mavlink2.MAVLink:
        mav = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        mav.robust_parsing = True
        if self._signing is not None:
            mav.signing = self._signing.state
        return mav

    # ---- queries -------------------------------------------------------------------

    @property
    def signing(self) -> bool:
        """True when a signing key is configured."""
        return self._signing is not None

    @property
    def peers(self) -> tuple[Peer, ...]:
        """Who gets telemetry: udpout endpoints, then telemetry peers, in the order they
        became known (contacts, who get replies only, are not listed)."""
        return tuple(peer for peer, _ in self._table.telemetry())

    def is_telemetry_peer(self, peer: Peer) -> bool:
        """True if ``broadcast`` reaches ``peer`` (a udpout endpoint or telemetry peer)."""
        return self._table.is_telemetry(peer)

    def local_address(self, index: int) -> Address:
        """(ip, port) socket ``index`` is bound to (useful with udpin port 0)."""
        host, port = self._socks[index].getsockname()[:2]
        return host, port

    def filenos(self) -> tuple[int, ...]:
        """File descriptors of every socket, for ``select`` (read-only use)."""
        return tuple(sock.fileno() for sock in self._socks)

    def trusted(self, msg: Message) -> bool:
        """True if ``msg`` may change state: signing is off, or it had a good signature."""
        return self._signing is None or bool(getattr(msg, "_signed", False))

    # ---- receive -------------------------------------------------------------------

    def receive(self, now_s: float | None = None) -> list[tuple[Peer, Message]]:
        """Read every pending datagram on every socket; return (peer, message) pairs.

        ``now_s``: the link clock (s) that peer expiry counts on (``link_clock()`` if
        None); peers and contacts silent for longer than the policy's ``ttl_s`` are
        dropped first. Bad data, unknown message ids and badly signed messages are
        counted and dropped. Valid messages make their sender a contact, a trusted
        HEARTBEAT a telemetry peer (docs/link.md).
        """
        self._check_open()
        now = self._link_clock() if now_s is None else now_s
        gone = self._table.expire(now)
        if gone:
            self.stats.expired += len(gone)
            self._targets = None
        out: list[tuple[Peer, Message]] = []
        for index, sock in enumerate(self._socks):
            for _ in range(self._max_datagrams):
                try:
                    data, addr = sock.recvfrom(MAX_DATAGRAM)
                except BlockingIOError:
                    break
                except (ConnectionRefusedError, ConnectionResetError):
                    continue  # ICMP port unreachable from an earlier send; not fatal
                except OSError:
                    self.stats.parse_errors += 1
                    break
                self.stats.datagrams_received += 1
                self.stats.bytes_received += len(data)
                peer: Peer = (index, (addr[0], addr[1]))
                out.extend(self._parse_datagram(peer, data, now))
        return out

    def _parse_datagram(self, peer: Peer, data: bytes, now: float) -> list[tuple[Peer, Message]]:
        mav = self._table.get(peer) or self._new_mav()
        good: list[tuple[Peer, Message]] = []
        chunk: bytes = data
        while True:
            try:
                msg = mav.parse_char(chunk)
            except mavlink2.MAVError:
                self.stats.parse_errors += 1
                break
            chunk = b""
            if msg is None:
                break
            if self._accept(msg):
                good.append((peer, msg))
        if mav.buf_len() > 0:  # truncated packet: datagrams never continue each other
            self.stats.parse_errors += 1
            mav.buf = bytearray()
            mav.buf_index = 0
            mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
        for _, msg in good:
            heard = self._table.heard(peer, mav, now, heartbeat=msg.get_type() == "HEARTBEAT",
                                      trusted=self.trusted(msg))
            if heard == "refused":
                self._refused(peer)
            elif heard == "new peer":
                self._targets = None
        self.stats.messages_received += len(good)
        return good

    def _refused(self, peer: Peer) -> None:
        self.stats.peers_refused += 1
        if not self._refusal_logged:
            self._refusal_logged = True
            ip, port = peer[1]
            logging.getLogger(__name__).warning(
                "link: %d telemetry peers already: HEARTBEAT from %s:%d not made a peer (it "
                "gets replies only); further refusals are counted, not logged",
                self._table.policy.max_peers, ip, port)

    def _accept(self, msg: Message) -> bool:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            reason = str(getattr(msg, "reason", ""))
            if self._signing is not None and "signature" in reason.lower():
                self.stats.bad_signatures += 1
            else:
                self.stats.parse_errors += 1
            return False
        if kind.startswith("UNKNOWN_"):
            self.stats.unknown_messages += 1
            return False
        if self._signing is None:
            return True
        verdict = self._signing.check(msg)
        if verdict == "bad":
            self.stats.bad_signatures += 1
            return False
        if verdict == "unsigned":
            self.stats.unsigned_received += 1
        return True

    # ---- send ----------------------------------------------------------------------

    def send(self, peer: Peer, msg: Message) -> bool:
        """Encode ``msg`` for ``peer`` (its own seq, signed if configured) and send it.

        Returns False if the OS refused the datagram (counted in stats.send_errors).
        Raises KeyError for a peer that is not a udpout endpoint, telemetry peer or
        contact (never heard from, or expired).
        """
        self._check_open()
        mav = self._table.get(peer)
        if mav is None:
            raise KeyError(f"unknown peer {peer}")
        return self._send_to([(peer, mav)], msg) == 1

    def broadcast(self, msg: Message, also: Peer | None = None) -> int:
        """Send ``msg`` once to every telemetry address, and to ``also`` (a requester) if
        it is not among them and still known; returns how many got it.

        If one remote address is known on several sockets, the first-known peer is used.
        The message is packed once (see ``_send_to``), not once per peer.
        """
        self._check_open()
        targets = self._targets
        if targets is None:
            targets = self._targets = self._telemetry_targets()
        if also is not None and all(also[1] != peer[1] for peer, _ in targets):
            mav = self._table.get(also)
            if mav is not None:
                targets = [*targets, (also, mav)]
        return self._send_to(targets, msg) if targets else 0

    def _telemetry_targets(self) -> list[tuple[Peer, mavlink2.MAVLink]]:
        """Who ``broadcast`` sends to: one peer per remote address, the first known.
        Kept until the table changes (an endpoint opened, a new peer, an expiry)."""
        seen: set[Address] = set()
        targets: list[tuple[Peer, mavlink2.MAVLink]] = []
        for peer, mav in self._table.telemetry():
            if peer[1] not in seen:
                seen.add(peer[1])
                targets.append((peer, mav))  # type: ignore[arg-type]
        return targets

    def _send_to(self, targets: list[tuple[Peer, mavlink2.MAVLink]], msg: Message) -> int:
        """Pack ``msg`` and send it to each target; returns how many datagrams went out.

        The payload is made once (``framing.payload_of``).  Sequence numbers stay per
        peer (each peer sees a gapless seq, as from a pymavlink link of its own): peers
        whose seq is the same share one packet; with signing each peer's packet is
        signed on its own (its own timestamp, as before).  The bytes are those of
        ``msg.pack(mav)`` with the peer's encoder; the message is left as pymavlink's
        ``pack`` leaves it (``get_msgbuf()`` the last packet sent).
        """
        msg_id, crc_extra, payload = payload_of(msg)
        payload = trim(payload)
        signing = None
        if self._signing is not None:
            self._signing.advance()
            signing = self._signing.state
        sysid, compid, socks = self.sysid, self.compid, self._socks
        last_seq, buf = -1, b""
        packets: dict[int, bytes] | None = None  # more than one seq among the targets
        sent = sent_bytes = 0
        for peer, mav in targets:
            seq = mav.seq
            if signing is not None:
                buf = frame(msg_id, crc_extra, payload, seq, sysid, compid, signing)
            elif seq != last_seq:
                if last_seq >= 0:
                    if packets is None:
                        packets = {last_seq: buf}
                    buf = packets.get(seq) or b""
                if not buf:
                    buf = frame(msg_id, crc_extra, payload, seq, sysid, compid)
                    if packets is not None:
                        packets[seq] = buf
                last_seq = seq
            mav.seq = (seq + 1) & 0xFF
            try:
                socks[peer[0]].sendto(buf, peer[1])
            except OSError:  # full buffer, unreachable, refused: UDP drops, so do we
                self.stats.send_errors += 1
                continue
            sent += 1
            sent_bytes += len(buf)
        stats = self.stats
        stats.messages_sent += sent
        stats.bytes_sent += sent_bytes
        if buf:
            record_packed(msg, buf)
        return sent

    # ---- lifetime ------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("UdpLinks is closed")

    def close(self) -> None:
        """Close every socket (idempotent)."""
        self._closed = True
        for sock in self._socks:
            sock.close()

    def __enter__(self) -> UdpLinks:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
