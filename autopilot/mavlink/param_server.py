"""MAVLink parameter protocol server (I/O-free) and the parameter file.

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

File format (``save_params`` / ``load_params``): YAML mapping ``NAME: value``.

A fleet's file (``ParamSections``, ``load_param_sections`` / ``save_param_sections``;
``autopilot --count N``) keeps one section per vehicle, keyed ``sysid_N``::

    sysid_1:
      CTRL_TYPE: 0
    sysid_2:
      CTRL_TYPE: 1

Each vehicle reads and saves only its own section; sections of sysids not in the fleet
of the moment are kept as they were.  A flat ``NAME: value`` file is a single vehicle's
and is refused as a fleet's (and a sectioned one as a single vehicle's: ``sysid_1`` is
no parameter name).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import yaml
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.files import write_atomic
from autopilot.mavlink.param_spec import NAME_MAX_CHARS, ParamSpec

Message = mavlink2.MAVLink_message


class ParamFileError(ValueError):
    """A parameter file is unreadable, corrupt, names an unknown parameter or is out of range."""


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


# ---- persistence ------------------------------------------------------------------


def save_params(path: str | os.PathLike[str], values: Mapping[str, float]) -> None:
    """Write ``NAME: value`` YAML atomically and durably (``autopilot.files.write_atomic``).

    Whole numbers are written as integers. Raises ValueError for a non-finite value
    (and leaves any existing file untouched).
    """
    path = Path(path)
    data: dict[str, int | float] = {}
    for name, value in values.items():
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{name}: cannot save non-finite value {value}")
        data[str(name)] = int(value) if value.is_integer() and abs(value) < 2**53 else value
    text = "# tricopter autopilot parameters: NAME: value\n" + yaml.safe_dump(
        data, sort_keys=False, default_flow_style=False
    )
    write_atomic(path, text, durable=True)  # a store: the rename itself is fsynced too


def load_params(path: str | os.PathLike[str], specs: Iterable[ParamSpec]) -> dict[str, float]:
    """Read a ``NAME: value`` YAML file and return the values it sets, validated.

    Names missing from the file are absent from the result (the server keeps their
    defaults). Raises FileNotFoundError if there is no file, and ParamFileError for
    unreadable or corrupt YAML, a non-mapping, an unknown name, a non-numeric value, or
    a value the spec rejects (out of range, non-integer for an integer type, NaN).
    """
    path = Path(path)
    data = _read_yaml(path)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParamFileError(f"{path}: expected a mapping NAME: value, got {type(data).__name__}")
    return check_values(data, specs, str(path))


def check_values(data: Mapping[object, object], specs: Iterable[ParamSpec],
                 where: str) -> dict[str, float]:
    """``NAME: value`` pairs read from a file, validated against ``specs``; ParamFileError
    (prefixed with ``where``) for an unknown name, a non-number or a rejected value."""
    by_name = {s.name: s for s in specs}
    out: dict[str, float] = {}
    for name, raw in data.items():
        if not isinstance(name, str) or name not in by_name:
            raise ParamFileError(f"{where}: unknown parameter {name!r}")
        if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
            raise ParamFileError(f"{where}: {name}: value must be a number, got {raw!r}")
        try:
            number = float(raw)
        except ValueError as exc:
            raise ParamFileError(f"{where}: {name}: value must be a number, got {raw!r}") \
                from exc
        try:
            out[name] = by_name[name].check(number)
        except ValueError as exc:
            raise ParamFileError(f"{where}: {exc}") from exc
    return out


# ---- a fleet's file: one section per sysid ---------------------------------------------

SECTION_RE = re.compile(r"^sysid_([0-9]{1,3})$")
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml: a 100-vehicle file is big


def section_name(sysid: int) -> str:
    """The key of ``sysid``'s section in a fleet's parameter file (``sysid_N``)."""
    return f"sysid_{sysid}"


def _read_yaml(path: Path) -> object:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamFileError(f"{path}: cannot read parameter file: {exc}") from exc
    try:
        return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        raise ParamFileError(f"{path}: not valid YAML: {exc}") from exc


def load_param_sections(path: str | os.PathLike[str]) -> dict[int, dict[str, object]]:
    """A fleet's file: sysid -> its section's raw ``NAME: value`` pairs (not yet checked
    against a table: ``check_values``).  FileNotFoundError if there is no file;
    ParamFileError for bad YAML, a flat single-vehicle file or a malformed section."""
    path = Path(path)
    data = _read_yaml(path)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParamFileError(f"{path}: expected sections sysid_N: {{NAME: value}}, got "
                             f"{type(data).__name__}")
    out: dict[int, dict[str, object]] = {}
    for key, section in data.items():
        match = SECTION_RE.match(key) if isinstance(key, str) else None
        if match is None:
            raise ParamFileError(
                f"{path}: {key!r} is not a section: a fleet's parameter file has one section "
                "per vehicle (sysid_1:, sysid_2:, ...), a flat NAME: value file is one "
                "vehicle's")
        if section is None:
            section = {}
        if not isinstance(section, dict):
            raise ParamFileError(f"{path}: {key}: expected a mapping NAME: value")
        out[int(match.group(1))] = section
    return out


def _number(value: object) -> int | float:
    number = float(value)  # type: ignore[arg-type]
    return int(number) if number.is_integer() and abs(number) < 2**53 else number


def save_param_sections(path: str | os.PathLike[str],
                        sections: Mapping[int, Mapping[str, object]]) -> None:
    """Write a fleet's file (sections in sysid order) atomically and durably.  ValueError
    for a non-finite or non-numeric value (the file is then left untouched)."""
    data: dict[str, dict[str, int | float]] = {}
    for sysid in sorted(sections):
        section: dict[str, int | float] = {}
        for name, value in sections[sysid].items():
            try:
                number = float(value)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                raise ValueError(f"sysid {sysid}: {name}: not a number: {value!r}") from None
            if not math.isfinite(number):
                raise ValueError(f"sysid {sysid}: {name}: cannot save non-finite value "
                                 f"{value}")
            section[str(name)] = _number(number)
        data[section_name(sysid)] = section
    text = ("# tricopter autopilot parameters: one section per vehicle, sysid_N: "
            "{NAME: value}\n"
            + yaml.dump(data, Dumper=_DUMPER, sort_keys=False, default_flow_style=False))
    write_atomic(Path(path), text, durable=True)


class ParamSections:
    """The parameter file of a fleet, kept by its one writer, the process.

    ``values(sysid, specs)`` checks a vehicle's section at start; ``put(sysid, values)``
    replaces that section in memory and marks the file dirty; ``flush()`` writes the
    whole file (every section, those of sysids not running included) once, however many
    changes came since the last flush: the fleet loop flushes after each pass.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        try:
            self.sections: dict[int, dict[str, object]] = load_param_sections(self.path)
        except FileNotFoundError:
            self.sections = {}
        self.dirty: set[int] = set()

    def values(self, sysid: int, specs: Iterable[ParamSpec]) -> dict[str, float]:
        """``sysid``'s saved values, checked against its table (ParamFileError)."""
        return check_values(self.sections.get(sysid, {}), specs,
                            f"{self.path}: {section_name(sysid)}")

    def put(self, sysid: int, values: Mapping[str, float]) -> None:
        """Replace ``sysid``'s section (written at the next ``flush``)."""
        self.sections[sysid] = dict(values)
        self.dirty.add(sysid)

    def flush(self) -> set[int]:
        """Write the file if a section changed; the sysids whose changes it held (empty
        if none).  OSError / ValueError if it could not be written (still dirty then)."""
        if not self.dirty:
            return set()
        save_param_sections(self.path, self.sections)
        done, self.dirty = self.dirty, set()
        return done
