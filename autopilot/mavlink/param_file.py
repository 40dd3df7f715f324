"""The parameter file: one vehicle's ``NAME: value`` YAML, or a fleet's, one section per
vehicle.

``save_params`` / ``load_params``: a YAML mapping ``NAME: value``.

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

from autopilot.files import write_atomic
from autopilot.mavlink.param_spec import ParamSpec


class ParamFileError(ValueError):
    """A parameter file is unreadable, corrupt, names an unknown parameter or is out of range."""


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
        self.relay: Callable[[int, dict[str, float]], object] | None = None
        """Set in a fleet's worker process other than the file's writer: ``put`` hands
        each section to it instead (``cli.fleet_workers``)."""

    def values(self, sysid: int, specs: Iterable[ParamSpec]) -> dict[str, float]:
        """``sysid``'s saved values, checked against its table (ParamFileError)."""
        return check_values(self.sections.get(sysid, {}), specs,
                            f"{self.path}: {section_name(sysid)}")

    def put(self, sysid: int, values: Mapping[str, float]) -> None:
        """Replace ``sysid``'s section (written at the next ``flush``, or handed to
        ``relay`` if set)."""
        if self.relay is not None:
            self.relay(sysid, dict(values))
            return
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
