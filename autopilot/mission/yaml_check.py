"""Checking YAML values field by field, with errors that name the file, the entry and
the key: the readers of mission, fleet and campaign files and the item kinds use these.

A :class:`Place` says where a value is (file, item and kind, or section) and builds the
:class:`MissionFileError`; the ``read_*`` functions take a mapping and a key and return
the checked value, for example::

    missions/bad.yaml: item 2 (waypoint): key 'z' must be >= 0 m, got -1
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping
from typing import Any

from autopilot.mission.file_error import MissionFileError
from autopilot.mission.yaml_text import format_number


def describe(value: Any) -> str:
    """Short human description of a YAML value, for error messages."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"boolean {'true' if value else 'false'}"
    if isinstance(value, (int, float)):
        return f"number {format_number(value)}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"string {shown!r}"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


def suggest(word: str, choices: tuple[str, ...] | list[str]) -> str:
    """"; did you mean 'x'?" for the closest of ``choices``, or ''."""
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


class Place:
    """Where we are in the document: builds messages and errors.

    ``item`` is the 1-based item number and ``kind`` its kind; ``section`` names any
    other part (``home``, ``fence polygon 2``, ``vehicle 3``) and wins over ``item``.
    """

    def __init__(
        self,
        source: str,
        item: int | None = None,
        kind: str | None = None,
        section: str | None = None,
    ) -> None:
        self.source = source
        self.item = item
        self.kind = kind
        self.section = section

    def where(self) -> str:
        """'file: item 2 (waypoint):', 'file: home:' or 'file:'."""
        if self.section is not None:
            return f"{self.source}: {self.section}:"
        if self.item is None:
            return f"{self.source}:"
        if self.kind is None:
            return f"{self.source}: item {self.item}:"
        return f"{self.source}: item {self.item} ({self.kind}):"

    def fail(self, text: str, key: str | None = None) -> MissionFileError:
        """The error ``text`` at this place (``key`` the offending key)."""
        return MissionFileError(
            f"{self.where()} {text}", source=self.source, item=self.item, key=key
        )


def check_keys(place: Place, data: Mapping, allowed: tuple[str, ...], what: str = "key"
               ) -> None:
    """Every key of ``data`` is a string among ``allowed``."""
    for key in data:
        if not isinstance(key, str):
            raise place.fail(f"{what} {key!r} is not a name (keys must be strings)",
                             key=str(key))
        if key not in allowed:
            listed = ", ".join(allowed) if allowed else "none"
            raise place.fail(
                f"{what} '{key}' is not allowed (allowed: {listed}){suggest(key, allowed)}",
                key=key,
            )


def read_number(
    place: Place,
    data: Mapping,
    key: str,
    *,
    default: float | None = None,
    required: bool = False,
    check: Callable[[float], bool] | None = None,
    rule: str = "",
) -> float | None:
    """Read a finite number; ``check``/``rule`` state a range such as '> 0 m/s'."""
    if key not in data:
        if required:
            raise place.fail(f"key '{key}' is missing (it is required)", key=key)
        return default
    value = data[key]
    if value is None:
        raise place.fail(f"key '{key}' has no value (expected a number)", key=key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise place.fail(f"key '{key}' must be a number, got {describe(value)}", key=key)
    number = float(value)
    if not math.isfinite(number):
        raise place.fail(f"key '{key}' must be a finite number, got {format_number(number)}",
                         key=key)
    if check is not None and not check(number):
        raise place.fail(f"key '{key}' must be {rule}, got {format_number(number)}", key=key)
    return number


def read_positive(place: Place, data: Mapping, key: str, unit: str, **kw: Any
                  ) -> float | None:
    """A number > 0 (``unit`` for the message)."""
    return read_number(place, data, key, check=lambda v: v > 0.0,
                       rule=f"> 0 {unit}".rstrip(), **kw)


def read_non_negative(place: Place, data: Mapping, key: str, unit: str, **kw: Any
                      ) -> float | None:
    """A number >= 0 (``unit`` for the message)."""
    return read_number(place, data, key, check=lambda v: v >= 0.0,
                       rule=f">= 0 {unit}".rstrip(), **kw)


def read_bool(place: Place, data: Mapping, key: str, default: bool) -> bool:
    """``true`` or ``false`` (``default`` when the key is absent)."""
    if key not in data:
        return default
    value = data[key]
    if not isinstance(value, bool):
        raise place.fail(f"key '{key}' must be true or false, got {describe(value)}", key=key)
    return value


def read_whole(place: Place, data: Mapping, key: str, *, required: bool = False,
               default: int = 0, minimum: int | None = None) -> int:
    """Read a whole number (``3`` or ``3.0``), optionally >= ``minimum``."""
    rule = "a whole number" + ("" if minimum is None else f" >= {minimum}")
    value = read_number(place, data, key, required=required, default=float(default),
                        check=lambda v: v.is_integer() and (minimum is None or v >= minimum),
                        rule=rule)
    return int(value)


def read_string(place: Place, data: Mapping, key: str, *, required: bool, default: str = ""
                ) -> str:
    """A string (``required``: present and not blank)."""
    if key not in data:
        if required:
            raise place.fail(f"key '{key}' is missing (it is required)", key=key)
        return default
    value = data[key]
    if not isinstance(value, str):
        raise place.fail(f"key '{key}' must be a string, got {describe(value)}", key=key)
    if required and not value.strip():
        raise place.fail(f"key '{key}' must not be empty", key=key)
    return value


def read_optional_xy(place: Place, data: Mapping, what: str
                     ) -> tuple[float | None, float | None]:
    """x and y, both or neither (neither: where the plan stands); ``what`` ends the
    message, e.g. 'to loiter at a point'."""
    if ("x" in data) != ("y" in data):
        missing = "y" if "x" in data else "x"
        raise place.fail(f"key '{missing}' is missing (give both x and y {what}, or neither "
                         "for where the vehicle is)", key=missing)
    return read_number(place, data, "x"), read_number(place, data, "y")
