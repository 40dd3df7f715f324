"""MAVLink 2 signing of one ``UdpLinks``: the shared pymavlink signing state and the check
of each incoming message's signature (docs/link.md, "Signing")."""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

SIGNING_KEY_LEN = 32
SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01T00:00:00Z, MAVLink signing epoch

Verdict = Literal["good", "bad", "unsigned"]


def allow_unsigned(mav: mavlink2.MAVLink, msg_id: int) -> bool:
    """Let unsigned messages through pymavlink; UdpLinks flags them instead of dropping."""
    del mav, msg_id
    return True


class LinkSigning:
    """One ``MAVLinkSigning`` state (key, link id, timestamp, replay table) shared by every
    peer's encoder, and what pymavlink's verdict on an incoming message means.

    ``clock`` (Unix seconds) feeds the outgoing timestamp (10 us units since the signing
    epoch, never going back).  ValueError for a key that is not 32 bytes or a link id
    outside 0..255.
    """

    def __init__(self, key: bytes, link_id: int, clock: Callable[[], float]) -> None:
        key = bytes(key)
        if len(key) != SIGNING_KEY_LEN:
            raise ValueError(f"signing key must be {SIGNING_KEY_LEN} bytes, got {len(key)}")
        if not 0 <= link_id <= 255:
            raise ValueError("link_id must be 0..255")
        self._clock = clock
        state = mavlink2.MAVLinkSigning()
        state.secret_key = key
        state.sign_outgoing = True
        state.link_id = link_id
        state.allow_unsigned_callback = allow_unsigned
        state.timestamp = self.now()
        self.state = state
        self._good_stamps: dict[tuple[int, int, int], int] = {}  # stream -> last good

    def now(self) -> int:
        """The signing timestamp of the clock now (10 us units since 2015-01-01)."""
        return max(0, int((self._clock() - SIGNING_EPOCH_UNIX_S) * 100_000))

    def advance(self) -> None:
        """Bring the outgoing timestamp up to the clock (before signing a message)."""
        self.state.timestamp = max(self.state.timestamp, self.now())

    def check(self, msg: mavlink2.MAVLink_message) -> Verdict:
        """``good`` (correctly signed), ``bad`` (signed, but a bad signature or a replayed
        or old timestamp: drop it) or ``unsigned`` (no signature, or MAVLink 1).

        pymavlink would either raise "Invalid signature" or, with the allow-unsigned
        callback, pass a bad one as unsigned: the header's signed flag against
        ``msg._signed`` tells the cases apart.  pymavlink records a stream's timestamp
        before it checks the signature, so after a bad one the stream's timestamp is put
        back to that of its last good message: otherwise a single forged packet with a
        future timestamp would lock the real sender out as "replayed".
        """
        signed_flag = bool(msg._header.incompat_flags & mavlink2.MAVLINK_IFLAG_SIGNED)
        is_good = bool(getattr(msg, "_signed", False))
        if signed_flag:
            buf = msg.get_msgbuf()
            stream = (buf[-13], msg.get_srcSystem(), msg.get_srcComponent())
            if is_good:
                self._good_stamps[stream] = int.from_bytes(buf[-12:-6], "little")
                return "good"
            self._restore_stamp(stream)
            return "bad"
        return "good" if is_good else "unsigned"

    def _restore_stamp(self, stream: tuple[int, int, int]) -> None:
        """Undo what a badly signed packet did to the replay table."""
        stamps = self.state.stream_timestamps
        good = self._good_stamps.get(stream)
        if good is None:
            stamps.pop(stream, None)
        else:
            stamps[stream] = good
