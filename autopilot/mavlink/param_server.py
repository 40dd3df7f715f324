"""MAVLink parameter protocol server (I/O-free); the file is ``param_file``.

Handles PARAM_REQUEST_LIST, PARAM_REQUEST_READ and PARAM_SET for one component and
answers with PARAM_VALUE (and PARAM_ERROR, see below). Nothing here touches a socket
or a clock: every call takes ``now_s`` and returns the messages to send.  The table is
a list of ``ParamSpec`` (``autopilot.mavlink.param_spec``).

Value encoding: **C-cast** (``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST``). The float
``param_value`` field carries the numeric value itself, integer parameters included
(INT32 5 goes on the wire as 5.0). This is what ArduPilot does, and the vehicle says it
is ArduPilot (HEARTBEAT autopilot 3), so MAVProxy (pymavlink ``mavparm``) and
QGroundControl read and write our integers as plain floats. The alternative, bytewise
encoding (the int's bytes reinterpreted as a float) is PX4's and would make those
clients show 5 as 7e-45. Integer parameters are therefore limited to |v| <= 2**24,
where a float32 holds every integer exactly. The PARAM_SET ``param_type`` field is not
trusted (pymavlink's ``param_set_send`` always says REAL32): the ParamSpec's type decides.

Replies:
- PARAM_VALUE messages are meant to be broadcast to every peer (the spec says so, and
  other ground stations keep their caches in step). PARAM_ERROR is addressed to the
  requester (its target fields) and is only useful to send to that peer.
- PARAM_REQUEST_LIST is paced: ``handle`` queues the whole table and returns nothing;
  ``poll(now_s, max_count)`` then returns the PARAM_VALUEs whose turn has come, at
  ``list_rate_hz`` measured on the ``now_s`` clock, in index order. A new request
  restarts the list from index 0.
- Unknown name or index (READ or SET): no PARAM_VALUE; a PARAM_ERROR
  (MAV_PARAM_ERROR_DOES_NOT_EXIST) to the requester when ``param_error`` is on. Older
  clients ignore PARAM_ERROR (it is work-in-progress in common.xml) and time out.
- Rejected PARAM_SET (NaN/inf, out of [minimum, maximum], non-integer for an integer
  type, or vetoed by ``on_change``): the current, unchanged value is broadcast in a
  PARAM_VALUE, as ArduPilot does, plus PARAM_ERROR VALUE_OUT_OF_RANGE to the requester.
- Accepted PARAM_SET: value stored, ``on_change(name, value)`` called if the value
  changed (a repeated PARAM_SET with the same value is only echoed), PARAM_VALUE echoed.
  ``on_change`` may raise ``ValueError`` to veto; the old value is then kept.
- Linked names (``ParamSpec.same_as``: two names of one setting): a value given, set
  or vetoed for one is stored for both, ``on_change`` is called once with the name that
  was set, and a PARAM_VALUE goes out for each name (the one set first).
- ``handle(msg, now_s, trusted=False)`` (unsigned on a signed link): reads answered,
  PARAM_SET refused with the current value and PARAM_ERROR PERMISSION_DENIED.
- Requests whose target_system is neither ours nor 0, or whose target_component is
  neither ours nor 0 (MAV_COMP_ID_ALL), are ignored.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.param_spec import NAME_MAX_CHARS, ParamSpec

Message = mavlink2.MAVLink_message


class ParamServer:
    """Parameter protocol for one MAVLink component (see the module docstring).

    ``values`` overrides defaults for some or all names (validated with
    ``ParamSpec.check``; unknown names or bad values raise ValueError). ``list_rate_hz``
    paces PARAM_REQUEST_LIST replies on the caller's ``now_s`` clock.
    """

    HANDLED_TYPES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})

    def __init__(
        self,
        specs: Iterable[ParamSpec],
        values: Mapping[str, float] | None = None,
        on_change: Callable[[str, float], None] | None = None,
        sysid: int = 1,
        compid: int = 1,
        list_rate_hz: float = 500.0,
        param_error: bool = True,
    ) -> None:
        self._specs: list[ParamSpec] = list(specs)
        self._index: dict[str, int] = {}
        for i, spec in enumerate(self._specs):
            if spec.name in self._index:
                raise ValueError(f"duplicate parameter name {spec.name}")
            self._index[spec.name] = i
        if len(self._specs) > 65535:
            raise ValueError("at most 65535 parameters (param_count is uint16)")
        if not list_rate_hz > 0:
            raise ValueError("list_rate_hz must be > 0")
        self._linked = _linked_names(self._specs, self._index)
        self._values: dict[str, float] = {s.name: s.check(s.default) for s in self._specs}
        for name, value in (values or {}).items():
            if name not in self._index:
                raise ValueError(f"unknown parameter {name!r}")
            self._store(name, self.spec(name).check(value))
        self._on_change = on_change
        self.sysid = sysid
        self.compid = compid
        self.list_rate_hz = float(list_rate_hz)
        self.param_error = param_error
        self._list_start_s: float | None = None
        self._list_next = 0

    # ---- table access -------------------------------------------------------------

    @property
    def specs(self) -> tuple[ParamSpec, ...]:
        """The parameter table in index order."""
        return tuple(self._specs)

    @property
    def values(self) -> dict[str, float]:
        """A copy of the current values by name (index order)."""
        return dict(self._values)

    @property
    def count(self) -> int:
        """Number of parameters (PARAM_VALUE.param_count)."""
        return len(self._specs)

    def spec(self, name: str) -> ParamSpec:
        """The spec for ``name``; KeyError if unknown."""
        return self._specs[self._index[name]]

    def value(self, name: str) -> float:
        """Current value of ``name``; KeyError if unknown."""
        return self._values[name]

    @property
    def pending_count(self) -> int:
        """PARAM_VALUEs still to send for the PARAM_REQUEST_LIST in progress."""
        return 0 if self._list_start_s is None else self.count - self._list_next

    def linked(self, name: str) -> tuple[str, ...]:
        """``name`` and the names that always hold its value (``ParamSpec.same_as``)."""
        return self._linked.get(name, (name,))

    def _store(self, name: str, value: float) -> None:
        for n in self.linked(name):
            self._values[n] = value

    def _value_msgs(self, name: str) -> list[Message]:
        return [self.param_value_msg(n) for n in self.linked(name)]

    def param_value_msg(self, name: str) -> Message:
        """PARAM_VALUE for ``name`` with its index and the table's count."""
        spec = self.spec(name)
        return mavlink2.MAVLink_param_value_message(
            spec.name.encode("ascii"), self._values[name], spec.param_type, self.count,
            self._index[name],
        )

    def set_value(
        self, name: str, value: float, now_s: float, notify: bool = False
    ) -> list[Message]:
        """The vehicle's own change: validate, store, return PARAM_VALUE to broadcast.

        Raises KeyError for an unknown name and ValueError for a bad value. ``on_change``
        is only called when ``notify`` is true (the vehicle usually made the change itself).
        """
        del now_s  # part of the handler signature; changes take effect at once
        new = self.spec(name).check(value)
        old = self._values[name]
        self._store(name, new)
        if notify and new != old and self._on_change is not None:
            try:
                self._on_change(name, new)
            except ValueError:
                self._store(name, old)
                raise
        return self._value_msgs(name)

    # ---- protocol -----------------------------------------------------------------

    def handle(self, msg: Message, now_s: float, trusted: bool = True) -> list[Message]:
        """Handle one decoded message; returns replies (empty for other types).

        ``trusted=False`` (an unsigned message on a signed link) still allows reads, but
        a PARAM_SET is refused: current value plus PARAM_ERROR PERMISSION_DENIED.
        """
        kind = msg.get_type()
        if kind not in self.HANDLED_TYPES or not self._for_us(msg):
            return []
        if kind == "PARAM_REQUEST_LIST":
            if self.count:
                self._list_start_s = now_s
                self._list_next = 0
            return []
        if kind == "PARAM_REQUEST_READ":
            return self._handle_read(msg)
        if not trusted:
            name = msg.param_id
            if name not in self._index:
                return self._error(msg, name, -1, mavlink2.MAV_PARAM_ERROR_PERMISSION_DENIED)
            return [self.param_value_msg(name)] + self._error(
                msg, name, self._index[name], mavlink2.MAV_PARAM_ERROR_PERMISSION_DENIED
            )
        return self._handle_set(msg)

    def poll(self, now_s: float, max_count: int | None = None) -> list[Message]:
        """PARAM_VALUEs of the list in progress that are due at ``now_s`` (at most max_count).

        The k-th parameter is due at ``start + k / list_rate_hz``; a late poll catches up.
        """
        if self._list_start_s is None:
            return []
        due_total = math.floor((now_s - self._list_start_s) * self.list_rate_hz + 1e-9) + 1
        stop = min(self.count, max(due_total, 0))
        if max_count is not None:
            stop = min(stop, self._list_next + max(max_count, 0))
        out = [self.param_value_msg(self._specs[i].name) for i in range(self._list_next, stop)]
        self._list_next = max(self._list_next, stop)
        if self._list_next >= self.count:
            self._list_start_s = None
            self._list_next = 0
        return out

    def _for_us(self, msg: Message) -> bool:
        return msg.target_system in (0, self.sysid) and msg.target_component in (0, self.compid)

    def _error(self, msg: Message, param_id: str, index: int, error: int) -> list[Message]:
        if not self.param_error:
            return []
        return [
            mavlink2.MAVLink_param_error_message(
                msg.get_srcSystem(), msg.get_srcComponent(),
                param_id.encode("ascii", errors="replace")[:NAME_MAX_CHARS],
                max(-1, min(index, 32767)), error,
            )
        ]

    def _handle_read(self, msg: Message) -> list[Message]:
        index = int(msg.param_index)
        if index >= 0:
            if index >= self.count:
                return self._error(msg, "", index, mavlink2.MAV_PARAM_ERROR_DOES_NOT_EXIST)
            return [self.param_value_msg(self._specs[index].name)]
        name = msg.param_id
        if name not in self._index:
            return self._error(msg, name, -1, mavlink2.MAV_PARAM_ERROR_DOES_NOT_EXIST)
        return [self.param_value_msg(name)]

    def _handle_set(self, msg: Message) -> list[Message]:
        name = msg.param_id
        if name not in self._index:
            return self._error(msg, name, -1, mavlink2.MAV_PARAM_ERROR_DOES_NOT_EXIST)
        old = self._values[name]
        try:
            new = self.spec(name).check(msg.param_value)
            self._store(name, new)
            if new != old and self._on_change is not None:
                self._on_change(name, new)
        except ValueError:
            self._store(name, old)
            return [self.param_value_msg(name)] + self._error(
                msg, name, self._index[name], mavlink2.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
            )
        return self._value_msgs(name)


def _linked_names(specs: list[ParamSpec], index: Mapping[str, int]
                  ) -> dict[str, tuple[str, ...]]:
    """Each linked name -> its group (itself first, then the others in table order).

    A ``same_as`` must name a parameter of the table that has no ``same_as`` itself, with
    the same type, bounds and default (one setting under two names).
    """
    groups: dict[str, list[str]] = {}
    for spec in specs:
        if not spec.same_as:
            continue
        if spec.same_as not in index:
            raise ValueError(f"{spec.name}: same_as {spec.same_as!r} is not in the table")
        target = specs[index[spec.same_as]]
        if target.same_as:
            raise ValueError(f"{spec.name}: same_as {target.name}, which has a same_as")
        if (spec.param_type, spec.default, spec.minimum, spec.maximum) != (
                target.param_type, target.default, target.minimum, target.maximum):
            raise ValueError(f"{spec.name}: type, default and bounds must be "
                             f"{target.name}'s")
        groups.setdefault(target.name, [target.name]).append(spec.name)
    out: dict[str, tuple[str, ...]] = {}
    for group in groups.values():
        for name in group:
            out[name] = (name, *(n for n in group if n != name))
    return out
