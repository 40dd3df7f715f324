"""COMMAND_LONG with COMMAND_ACK tracking and retries, I/O-free.

``Commands.send(...)`` returns a ``CommandHandle`` and the COMMAND_LONG to send;
``handle(msg, now_s)`` matches COMMAND_ACKs (by command id, from the target, to us or
broadcast); ``poll(now_s)`` resends after ``timeout_s`` with ``confirmation`` counted up
(MAVLink command protocol) and gives up after ``attempts``. ``MAV_RESULT_IN_PROGRESS``
keeps a command open without resending. One command per id is open at a time: a new one
supersedes the old, which ends with an error. Times are the caller's clock, s.

Retry policy (``RETRY_TIMEOUT_S``, ``ATTEMPTS``; ``gcs.protocol.param_client`` uses it for parameter
sets too): every 0.5 s, 10 attempts, so 5 s of silence before giving up.  An attempt
fails when the command or its ACK is lost, with q = 1 - (1 - p)^2 for a loss p each way
(0.36 at 20 %): 3 attempts would lose 1 command in 21 at 20 % loss, 10 lose 1 in 27 000
(1 in 800 at 30 %).  Resending is safe: the vehicle answers a retransmission (same
fields, higher confirmation) with its first result without running it again.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

Message = mavlink2.MAVLink_message
ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED
IN_PROGRESS = mavlink2.MAV_RESULT_IN_PROGRESS
RETRY_TIMEOUT_S = 0.5
ATTEMPTS = 10


def result_name(result: int) -> str:
    """Short MAV_RESULT name, e.g. 'DENIED'."""
    entry = mavlink2.enums["MAV_RESULT"].get(result)
    return entry.name.removeprefix("MAV_RESULT_") if entry else f"result {result}"


@dataclass
class CommandHandle:
    """One command's fate. ``done`` once acknowledged, refused or timed out."""

    label: str
    command: int
    params: tuple[float, ...]
    result: int | None = None
    error: str | None = None
    done: bool = False
    attempts: int = 0
    on_done: Callable[[CommandHandle], None] | None = None
    _event: threading.Event = field(default_factory=threading.Event, repr=False)

    @property
    def accepted(self) -> bool:
        return self.done and self.result == ACCEPTED

    @property
    def message(self) -> str:
        """One line for the log: 'arm: accepted', 'arm: refused (DENIED)', or the
        ``error`` when there is one ('arm: no answer from the vehicle (10 tries)')."""
        if not self.done:
            return f"{self.label}: waiting for the vehicle"
        if self.accepted:
            return f"{self.label}: accepted"
        if self.error is not None:  # why, in words (a timeout, or a refusal explained)
            return f"{self.label}: {self.error}"
        return f"{self.label}: refused ({result_name(self.result)})"

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until done (for threads other than the link's); True if done."""
        return self._event.wait(timeout_s)

    def finish(self, result: int | None, error: str | None = None) -> None:
        self.result, self.error, self.done = result, error, True
        self._event.set()
        if self.on_done is not None:
            self.on_done(self)


@dataclass
class _Open:
    handle: CommandHandle
    target: tuple[int, int]
    sent_s: float
    progress: bool = False


class Commands:
    """Open commands by id (see module doc). ``sysid``/``compid`` are ours."""

    def __init__(self, sysid: int = 255, compid: int = 190,
                 timeout_s: float = RETRY_TIMEOUT_S, attempts: int = ATTEMPTS,
                 progress_timeout_s: float = 10.0) -> None:
        self.timeout_s = timeout_s
        self.attempts = attempts
        self.progress_timeout_s = progress_timeout_s
        self._own = (sysid, compid)
        self._mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._open: dict[int, _Open] = {}

    @property
    def pending(self) -> list[CommandHandle]:
        return [o.handle for o in self._open.values()]

    def _encode(self, o: _Open) -> Message:
        p = list(o.handle.params) + [0.0] * (7 - len(o.handle.params))
        return self._mav.command_long_encode(*o.target, o.handle.command,
                                             o.handle.attempts - 1, *p)

    def send(self, label: str, command: int, params: Sequence[float], target: tuple[int, int],
             now_s: float, on_done: Callable[[CommandHandle], None] | None = None
             ) -> tuple[CommandHandle, list[Message]]:
        """Open a command; returns its handle and the COMMAND_LONG to send now."""
        values = tuple(float(v) for v in params)
        if len(values) > 7 or any(math.isinf(v) for v in values):
            raise ValueError(f"{label}: need up to 7 params, none infinite, got {values}")
        old = self._open.pop(command, None)
        if old is not None:
            old.handle.finish(None, f"superseded by {label}")
        handle = CommandHandle(label, command, values, attempts=1, on_done=on_done)
        o = _Open(handle, target, now_s)
        self._open[command] = o
        return handle, [self._encode(o)]

    def handle(self, msg: Message, now_s: float) -> list[CommandHandle]:
        """Take a COMMAND_ACK; returns the handles it finished."""
        if msg.get_type() != "COMMAND_ACK":
            return []
        o = self._open.get(msg.command)
        if o is None or (msg.get_srcSystem(), msg.get_srcComponent()) != o.target:
            return []
        to = (getattr(msg, "target_system", 0), getattr(msg, "target_component", 0))
        if to[0] not in (0, self._own[0]) or to[1] not in (0, self._own[1]):
            return []
        if msg.result == IN_PROGRESS:
            o.progress, o.sent_s = True, now_s
            return []
        del self._open[msg.command]
        o.handle.finish(msg.result)
        return [o.handle]

    def poll(self, now_s: float) -> tuple[list[Message], list[CommandHandle]]:
        """(COMMAND_LONGs to resend, handles that timed out)."""
        resend: list[Message] = []
        failed: list[CommandHandle] = []
        for command, o in list(self._open.items()):
            wait = self.progress_timeout_s if o.progress else self.timeout_s
            if now_s - o.sent_s < wait:
                continue
            if o.progress or o.handle.attempts >= self.attempts:
                del self._open[command]
                tries = o.handle.attempts
                o.handle.finish(None, f"no answer from the vehicle ({tries} tries)")
                failed.append(o.handle)
                continue
            o.handle.attempts += 1
            o.sent_s = now_s
            resend.append(self._encode(o))
        return resend, failed

    def cancel_all(self, reason: str) -> list[CommandHandle]:
        """End every open command with ``reason`` (e.g. the link was lost)."""
        ended = [o.handle for o in self._open.values()]
        self._open.clear()
        for h in ended:
            h.finish(None, reason)
        return ended
