"""Ground side of the MAVLink parameter protocol, I/O-free.

``ParamClient`` keeps the vehicle's parameter table from PARAM_VALUE messages (every
PARAM_VALUE counts, whoever asked). ``fetch`` sends PARAM_REQUEST_LIST; when the list
stalls for ``quiet_s`` the missing indices are asked for one by one with
PARAM_REQUEST_READ (up to ``attempts`` rounds). ``set`` sends PARAM_SET and waits for the
echo: a PARAM_VALUE of that name with the requested value (as float32) means accepted.
A PARAM_VALUE of that name with another value does not end the set, as in
QGroundControl's ParameterManager: nothing ties a PARAM_VALUE to the request it answers,
so it may be the late answer to an earlier read or set. The set is resent at once (as
on a timeout, an attempt counted); it is refused, with the value the vehicle kept, only
if the vehicle still reports another value once the ``attempts`` are spent. A
PARAM_ERROR gives the refusal its reason (DOES_NOT_EXIST ends the set at once). No echo
within ``timeout_s`` resends, up to ``attempts`` (the command retry policy of
``gcs.protocol.command_client``: 0.5 s, 10 attempts).
Values use C-cast encoding (integers travel as plain floats, as ArduPilot does).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.protocol.command_client import ATTEMPTS, RETRY_TIMEOUT_S

Message = mavlink2.MAVLink_message
REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INTEGER_TYPES = frozenset({
    mavlink2.MAV_PARAM_TYPE_UINT8, mavlink2.MAV_PARAM_TYPE_INT8, mavlink2.MAV_PARAM_TYPE_UINT16,
    mavlink2.MAV_PARAM_TYPE_INT16, mavlink2.MAV_PARAM_TYPE_UINT32, mavlink2.MAV_PARAM_TYPE_INT32,
})


@dataclass(frozen=True)
class ParamEntry:
    """One vehicle parameter as last reported."""

    name: str
    value: float
    param_type: int
    index: int

    @property
    def is_integer(self) -> bool:
        return self.param_type in INTEGER_TYPES

    def text(self) -> str:
        """The value as the UI shows it (integers without a decimal point)."""
        if self.is_integer:
            return str(int(round(self.value)))
        return f"{self.value:.7g}"


def parse_value(entry: ParamEntry | None, text: str) -> float:
    """Validate user input for a parameter: a finite number, whole for integer types.

    Raises ValueError with a message for the UI.
    """
    try:
        value = float(text.strip())
    except ValueError:
        raise ValueError(f"{text.strip() or 'nothing'!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError("the value must be finite")
    if entry is not None and entry.is_integer and value != round(value):
        raise ValueError(f"{entry.name} is an integer parameter")
    if abs(value) > 3.0e38:
        raise ValueError("the value does not fit a float32")
    return value


def same_value(a: float, b: float) -> bool:
    """Equal once both are float32 (the wire format)."""
    return bool(np.float32(a) == np.float32(b))


@dataclass
class ParamSetHandle:
    """A PARAM_SET's fate: ``accepted`` with ``echo`` the value the vehicle reports."""

    name: str
    requested: float
    done: bool = False
    accepted: bool = False
    echo: float | None = None
    error: str | None = None
    attempts: int = 1
    on_done: Callable[[ParamSetHandle], None] | None = None
    _event: threading.Event = field(default_factory=threading.Event, repr=False)

    @property
    def message(self) -> str:
        """One line for the log."""
        if not self.done:
            return f"{self.name}: waiting for the echo"
        if self.accepted:
            return f"{self.name} = {self.echo:.7g} (echoed by the vehicle)"
        if self.echo is not None:
            return f"{self.name}: refused, the vehicle kept {self.echo:.7g}" + (
                f" ({self.error})" if self.error else "")
        return f"{self.name}: {self.error}"

    def wait(self, timeout_s: float | None = None) -> bool:
        return self._event.wait(timeout_s)

    def finish(self, accepted: bool, echo: float | None, error: str | None = None) -> None:
        self.done, self.accepted, self.echo, self.error = True, accepted, echo, error
        self._event.set()
        if self.on_done is not None:
            self.on_done(self)


@dataclass
class _Set:
    handle: ParamSetHandle
    param_type: int
    sent_s: float
    kept: float | None = None  # another value the vehicle reported, last heard
    due: bool = False  # resend at the next poll (another value was reported)


class ParamClient:
    """The GCS's copy of the vehicle's parameters (see module doc)."""

    def __init__(self, sysid: int = 255, compid: int = 190,
                 timeout_s: float = RETRY_TIMEOUT_S, attempts: int = ATTEMPTS,
                 quiet_s: float = 1.0, reads_per_poll: int = 10) -> None:
        self.timeout_s = timeout_s
        self.attempts = attempts
        self.quiet_s = quiet_s
        self.reads_per_poll = reads_per_poll
        self.params: dict[str, ParamEntry] = {}
        self.count: int | None = None
        self._by_index: dict[int, str] = {}
        self._mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._target = (1, 1)
        self._fetching = False
        self._fetch_rounds = 0
        self._last_value_s = 0.0
        self._sets: dict[str, _Set] = {}

    # ---- state ---------------------------------------------------------------------

    @property
    def progress(self) -> tuple[int, int]:
        """(parameters known, count the vehicle announced or 0)."""
        return len(self.params), self.count or 0

    @property
    def fetching(self) -> bool:
        return self._fetching

    @property
    def complete(self) -> bool:
        return self.count is not None and len(self._by_index) >= self.count

    # ---- requests ------------------------------------------------------------------

    def fetch(self, target: tuple[int, int], now_s: float) -> list[Message]:
        """PARAM_REQUEST_LIST: (re)load the whole table."""
        self._target = target
        self._fetching, self._fetch_rounds, self._last_value_s = True, 0, now_s
        return [self._mav.param_request_list_encode(*target)]

    def read(self, name: str, target: tuple[int, int]) -> list[Message]:
        """PARAM_REQUEST_READ by name."""
        self._target = target
        return [self._mav.param_request_read_encode(*target, name.encode("ascii"), -1)]

    def set(self, name: str, value: float, target: tuple[int, int], now_s: float,
            on_done: Callable[[ParamSetHandle], None] | None = None
            ) -> tuple[ParamSetHandle, list[Message]]:
        """PARAM_SET ``name`` = ``value``; the handle ends on the echo."""
        if not name or len(name) > 16 or not name.isascii():
            raise ValueError(f"bad parameter name {name!r}")
        if not math.isfinite(value):
            raise ValueError(f"{name}: value must be finite")
        self._target = target
        old = self._sets.pop(name, None)
        if old is not None:
            old.handle.finish(False, None, "superseded by a newer set")
        entry = self.params.get(name)
        ptype = entry.param_type if entry is not None else REAL32
        handle = ParamSetHandle(name, float(value), on_done=on_done)
        self._sets[name] = _Set(handle, ptype, now_s)
        return handle, [self._encode_set(name, value, ptype)]

    def _encode_set(self, name: str, value: float, ptype: int) -> Message:
        return self._mav.param_set_encode(*self._target, name.encode("ascii"), value, ptype)

    # ---- replies -------------------------------------------------------------------

    def handle(self, msg: Message, now_s: float) -> tuple[list[ParamEntry], list[ParamSetHandle]]:
        """Take PARAM_VALUE / PARAM_ERROR; returns (updated entries, finished sets)."""
        kind = msg.get_type()
        if kind == "PARAM_ERROR":
            return [], self._on_error(msg)
        if kind != "PARAM_VALUE":
            return [], []
        name = msg.param_id
        entry = ParamEntry(name, float(msg.param_value), msg.param_type, msg.param_index)
        self.params[name] = entry
        if msg.param_count and msg.param_count != 65535:
            self.count = msg.param_count
        if 0 <= msg.param_index < 65535:
            self._by_index[msg.param_index] = name
        self._last_value_s = now_s
        if self._fetching and self.complete:
            self._fetching = False
        return [entry], self._on_value(entry)

    def _on_value(self, entry: ParamEntry) -> list[ParamSetHandle]:
        """A pending set of ``entry.name``: accepted if the value is the one set;
        otherwise resent, or refused once its attempts are spent (see module doc)."""
        pending = self._sets.get(entry.name)
        if pending is None:
            return []
        if same_value(entry.value, pending.handle.requested):
            del self._sets[entry.name]
            pending.handle.finish(True, entry.value)
            return [pending.handle]
        pending.kept = entry.value
        if pending.handle.attempts < self.attempts:
            pending.due = True  # maybe the late answer to an earlier request: ask again
            return []
        return [self._refused(entry.name, pending)]

    def _refused(self, name: str, pending: _Set) -> ParamSetHandle:
        """End ``pending``: the vehicle kept ``pending.kept``."""
        del self._sets[name]
        pending.handle.finish(False, pending.kept, pending.handle.error or "value refused")
        return pending.handle

    def _on_error(self, msg: Message) -> list[ParamSetHandle]:
        pending = self._sets.get(msg.param_id)
        if pending is None:
            return []
        entry = mavlink2.enums["MAV_PARAM_ERROR"].get(msg.error)
        why = entry.name.removeprefix("MAV_PARAM_ERROR_") if entry else f"error {msg.error}"
        if msg.error == mavlink2.MAV_PARAM_ERROR_DOES_NOT_EXIST:
            del self._sets[msg.param_id]
            pending.handle.finish(False, None, f"no such parameter ({why})")
            return [pending.handle]
        pending.handle.error = why  # the reason, should the vehicle keep its value
        return []

    def poll(self, now_s: float) -> tuple[list[Message], list[ParamSetHandle]]:
        """(messages to send, sets ended unanswered: refused if the vehicle reported
        another value, else no echo)."""
        out: list[Message] = []
        failed: list[ParamSetHandle] = []
        for name, s in list(self._sets.items()):
            if not s.due and now_s - s.sent_s < self.timeout_s:
                continue
            if s.handle.attempts >= self.attempts:
                if s.kept is not None:  # the last attempt's answer lost: the value kept
                    failed.append(self._refused(name, s))
                    continue
                del self._sets[name]
                tries = s.handle.attempts
                s.handle.finish(False, None, f"no echo from the vehicle ({tries} tries)")
                failed.append(s.handle)
                continue
            s.handle.attempts += 1
            s.sent_s, s.due = now_s, False
            out.append(self._encode_set(name, s.handle.requested, s.param_type))
        if self._fetching and now_s - self._last_value_s >= self.quiet_s:
            out += self._request_missing(now_s)
        return out, failed

    def _request_missing(self, now_s: float) -> list[Message]:
        if self._fetch_rounds >= self.attempts:
            self._fetching = False
            return []
        self._fetch_rounds += 1
        self._last_value_s = now_s
        if self.count is None:
            return [self._mav.param_request_list_encode(*self._target)]
        missing = [i for i in range(self.count) if i not in self._by_index]
        return [self._mav.param_request_read_encode(*self._target, b"", i)
                for i in missing[:self.reads_per_poll]]
