"""The mission item registry: every item kind, in documentation order, and its dispatch.

Adding an item kind is one module in ``autopilot/mission/items/`` declaring its model
dataclass and a ``KIND`` (``items.kind.ItemKind``: YAML, MAVLink, flight and table
row), and one entry in ``KINDS``.  The YAML reader and writer, the MAVLink codec, the
vehicle's upload checks (``wire``), the navigator and the ground station's mission table
read this module.  ``register`` adds a kind at run time (a plug-in, a test).
"""

from __future__ import annotations

import re
from dataclasses import fields, is_dataclass
from typing import Any

from autopilot.mission.items import (
    change_speed,
    command,
    condition_yaw,
    delay,
    jump,
    land,
    land_start,
    lissajous,
    loiter_turns,
    loiter_unlimited,
    roi,
    roi_none,
    rtl,
    spline_waypoint,
    takeoff,
    waypoint,
)
from autopilot.mission.items.kind import ItemKind, MavCommand, Row, cell, is_number

KINDS: tuple[ItemKind, ...] = (
    takeoff.KIND, waypoint.KIND, lissajous.KIND, land.KIND, rtl.KIND, delay.KIND,
    change_speed.KIND, loiter_unlimited.KIND, loiter_turns.KIND, spline_waypoint.KIND,
    condition_yaw.KIND, roi.KIND, roi_none.KIND, jump.KIND, land_start.KIND, command.KIND,
)
"""The shipped kinds, in the order the documentation and error messages list them."""

_by_key: dict[str, ItemKind] = {}
_by_type: dict[type, ItemKind] = {}
_by_command: dict[int, tuple[ItemKind, MavCommand]] = {}


def register(kind: ItemKind) -> ItemKind:
    """Add ``kind`` to the registry (after the others); ValueError if its key, class or
    a MAV_CMD is taken."""
    if kind.key in _by_key:
        raise ValueError(f"item kind '{kind.key}' is already registered")
    if kind.item_type in _by_type:
        raise ValueError(f"{kind.item_type.__name__} is already the item of kind "
                         f"'{_by_type[kind.item_type].key}'")
    for c in kind.commands:
        if c.number in _by_command:
            raise ValueError(f"MAV_CMD {c.number} is already decoded by kind "
                             f"'{_by_command[c.number][0].key}'")
    _by_key[kind.key] = kind
    _by_type[kind.item_type] = kind
    for c in kind.commands:
        _by_command[c.number] = (kind, c)
    return kind


def unregister(key: str) -> None:
    """Remove the kind named ``key`` (KeyError if there is none)."""
    kind = _by_key.pop(key)
    del _by_type[kind.item_type]
    for c in kind.commands:
        del _by_command[c.number]


def kinds() -> tuple[ItemKind, ...]:
    """Every registered kind, shipped ones first, in registration order."""
    return tuple(_by_key.values())


def keys() -> tuple[str, ...]:
    """The YAML keys of the registered kinds ('takeoff', 'waypoint', ...)."""
    return tuple(_by_key)


def kind_named(key: str) -> ItemKind | None:
    """The kind whose YAML key is ``key``, or None."""
    return _by_key.get(key)


def kind_of(item: Any) -> ItemKind:
    """The kind of a mission item; TypeError for anything else."""
    kind = _by_type.get(type(item))
    if kind is None:
        raise TypeError(f"not a mission item: {item!r}")
    return kind


def is_item(item: Any) -> bool:
    """True when ``item``'s class is a registered kind's."""
    return type(item) in _by_type


def command_kind(number: int) -> tuple[ItemKind, MavCommand] | None:
    """The kind that decodes MAV_CMD ``number`` and what it accepts, or None."""
    return _by_command.get(number)


def commands() -> tuple[MavCommand, ...]:
    """Every MAV_CMD a registered kind decodes, by number."""
    return tuple(c for _k, c in sorted(_by_command.values(), key=lambda kc: kc[1].number))


def plan_row(item: Any) -> Row:
    """(kind, x, y, z, detail) strings of the ground station's mission table.

    An item of a class the registry does not know shows its snake-case class name, its
    position and its other fields.
    """
    if is_item(item):
        return kind_of(item).row(item)
    xyz = (cell(getattr(item, k, None)) for k in ("north_m", "east_m", "alt_m"))
    return (class_key(item), *xyz, _fields_text(item))


def class_key(item: Any) -> str:
    """'loiter_turns' for a LoiterTurns: a class's snake-case name."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", type(item).__name__).lower()


def _fields_text(item: Any) -> str:
    """'name value, ...' of a dataclass item's fields (positions left out: own columns)."""
    if not is_dataclass(item):
        return ""
    skip = {"north_m", "east_m", "alt_m"}
    return ", ".join(f"{f.name} {cell(v) if is_number(v) else v}" for f in fields(item)
                     if f.name not in skip and (v := getattr(item, f.name)) is not None)


for _kind in KINDS:
    register(_kind)
