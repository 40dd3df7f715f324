"""What an item-kind module declares about its kind (``ItemKind``), read by the registry.

Each mission item kind is one module in ``autopilot/mission/items/`` holding its model
dataclass and a ``KIND``; ``autopilot.mission.items.registry`` lists them.  A kind says
how it is written in YAML mission files (its key, allowed keys, parse and dump), as
MAVLink mission items (its MAV_CMDs, encode and decode, through the codec's
``ItemEncoder`` / ``ItemDecoder``), how the navigator flies it (``fly``, through the
``Pilot`` of ``items.pilot``) and how the ground station's mission table shows it
(``row``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from autopilot.mission.items.pilot import Pilot
from autopilot.mission.mav_frames import MissionCodecError
from autopilot.mission.yaml_check import Place

Row = tuple[str, str, str, str, str]
"""A mission-table row: kind, x, y, z, detail."""
Pairs = list[tuple[str, float | bool]]
"""An item's YAML keys and values, in writing order (defaults left out)."""

NO_POSITION, OPTIONAL_POSITION, POSITION = "none", "optional", "required"


def is_number(value: Any) -> bool:
    """True for a finite int or float (not a bool)."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def xy_pairs(north_m: float | None, east_m: float | None) -> Pairs:
    """The ``x``, ``y`` YAML keys of an optional point (none: where the plan stands)."""
    return [] if north_m is None or east_m is None else [("x", north_m), ("y", east_m)]


def cell(value: Any) -> str:
    """A mission-table cell for a number: '5', '0.25'; '-' for None or anything else."""
    return f"{value:g}" if is_number(value) else "-"


@dataclass(frozen=True)
class MavCommand:
    """One MAV_CMD a kind decodes, and what the vehicle accepts in it.

    ``name`` is the short name the codec's errors use (``NAV_WAYPOINT``); empty for the
    payload commands, which pymavlink names and the "supported" list leaves out.
    ``nan_ok`` are the params (1..7) where NaN is accepted (MAVLink gives NaN a meaning
    there, or the param is empty).  ``position``: ``POSITION`` when x/y are a position
    the command needs (MAV_FRAME_MISSION is refused), ``OPTIONAL_POSITION`` when x/y are
    a position that may be "here", ``NO_POSITION`` otherwise.
    """

    number: int
    name: str
    nan_ok: frozenset[int]
    position: str = NO_POSITION


class MavFields(Protocol):
    """The MISSION_ITEM_INT fields a decoder reads (``autopilot.mission.mav_item.MavItem``)."""

    seq: int
    frame: int
    command: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float


class ItemEncoder(Protocol):
    """The codec's side of an ``encode`` hook: appends MAVLink items for one item.

    ``index`` is the item's index in the mission; ``cruise_m_s`` the cruise speed at this
    point (a change_speed sets it); ``lissajous`` and ``sample_spacing_m`` the caller's
    choice for curves (``codec.mission_to_mav_items``).
    """

    index: int
    acceptance_radius_m: float
    cruise_m_s: float
    lissajous: str
    sample_spacing_m: float

    def add(self, command: int, frame: int | None = None, **fields: float | int) -> int:
        """Append an item (in the mission's frame unless ``frame``); its seq."""

    def position(self, north_m: float | None, east_m: float | None, alt_m: float
                 ) -> dict[str, float | int]:
        """x, y, z fields for a local point (None north/east: the current position)."""

    def after_all(self, fix: Callable[[Sequence[int]], None]) -> None:
        """Call ``fix(first_seq)`` once every item is encoded; ``first_seq[i]`` is the seq
        of item i's first MAVLink item."""

    def patch(self, seq: int, **fields: float | int) -> None:
        """Change fields of the item at ``seq``."""


class ItemDecoder(Protocol):
    """The codec's side of a ``decode`` hook: positions in local metres, checked params."""

    def fail(self, item: MavFields, text: str) -> MissionCodecError:
        """The error ``text`` about ``item`` (its seq and command named)."""

    def frame_error(self, item: MavFields) -> MissionCodecError:
        """The error for a frame this command cannot use."""

    def altitude(self, item: MavFields) -> float:
        """z as metres above home."""

    def horizontal(self, item: MavFields, optional: bool
                   ) -> tuple[float | None, float | None]:
        """(north_m, east_m); (None, None) for 'current position' when ``optional``."""

    def param(self, item: MavFields, name: str, value: float, *,
              minimum: float | None = None, strict: bool = False, unit: str = "") -> float:
        """A finite parameter (optionally >= or > ``minimum``), float32 noise removed."""

    def whole(self, item: MavFields, name: str, value: float, minimum: int) -> int:
        """A parameter that must be a whole number >= ``minimum``."""


@dataclass(frozen=True)
class SeqMap:
    """How decoded MAVLink items map onto the mission's items, for an item that names
    another by seq (``ItemKind.resolve``).

    ``first`` is the seq of the first decoded item, ``count`` the number of decoded
    items, ``position`` this item's place among them (from 0), ``index_at[k]`` the
    mission index of the first flown item at or after place k, ``flown`` how many items
    fly.
    """

    first: int
    count: int
    position: int
    index_at: tuple[int, ...]
    flown: int


@dataclass(frozen=True)
class ItemKind:
    """One mission item kind (see module doc).

    ``key`` names it in YAML files, ``item_type`` is its model dataclass; ``yaml_keys``
    its allowed keys in documentation order and ``yaml_example`` a value for error
    messages (``{x: 5, y: 0, z: 5}``).  ``parse(place, mapping)`` builds the item from
    its checked mapping, ``dump(item)`` gives its keys back.  ``commands`` are the
    MAV_CMDs it decodes; ``encode(item, encoder)`` appends its MAVLink items, ``decode``
    turns one of its commands back into an item (None: it flies nothing).  ``fly(item,
    pilot)`` plans its flight, ``row(item)`` is its mission-table row.

    ``instant``: flies nothing and takes no time (a speed, a region of interest, a
    marker): the navigator looks past it for the next point.  ``check(item, index,
    items, place)`` judges the item within its mission file, ``resolve(item, mav,
    seqs, decoder)`` within its decoded MAVLink items (an item that names another).
    """

    key: str
    item_type: type
    yaml_keys: tuple[str, ...]
    yaml_example: str
    parse: Callable[[Place, Mapping[str, Any]], Any]
    dump: Callable[[Any], Pairs]
    commands: tuple[MavCommand, ...]
    encode: Callable[[Any, ItemEncoder], None]
    decode: Callable[[MavFields, ItemDecoder], Any] | None
    fly: Callable[[Any, Pilot], None]
    row: Callable[[Any], Row]
    instant: bool = False
    check: Callable[[Any, int, Sequence[Any], Place], None] | None = None
    resolve: Callable[[Any, MavFields, SeqMap, ItemDecoder], Any] | None = None

    def __post_init__(self) -> None:
        if not self.key.isidentifier() or self.key != self.key.lower():
            raise ValueError(f"item kind key {self.key!r}: lower-case letters, digits and _")
        if len({c.number for c in self.commands}) != len(self.commands):
            raise ValueError(f"item kind {self.key}: a command is listed twice")
