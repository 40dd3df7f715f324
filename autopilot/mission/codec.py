"""Missions <-> MAVLink mission items (MISSION_ITEM_INT fields, as ``MavItem``).

Each item kind encodes and decodes itself (``autopilot.mission.items``: the module of
each kind says which MAV_CMD it becomes and how); this module drives them over a whole
mission through ``mav_coding``'s encoder and decoder.

Encoding (``mission_to_mav_items``): the mission's cruise speed goes first as a
DO_CHANGE_SPEED (after the home item, if asked for), then each item's MAVLink items;
position-less commands go in MAV_FRAME_MISSION.  A lissajous item is an error unless
``lissajous='sample'`` (``items.lissajous``).

Decoding (``mav_items_to_mission``) accepts frames GLOBAL (0) and GLOBAL_INT (5) with
AMSL altitude (alt above home = z - home.alt_m), GLOBAL_RELATIVE_ALT (3) and its _INT
twin (6), LOCAL_NED (1: x, y are metres * 1e4 north/east of home, z is down) and MISSION
(2, for commands without a position).  A leading DO_CHANGE_SPEED sets the mission's
cruise speed; an item that names another by seq (DO_JUMP) is mapped onto the decoded
mission's items (``ItemKind.resolve``).

Seq 0 is home (and skipped) when it is a NAV_WAYPOINT in an absolute-altitude global
frame (0 or 5), as QGroundControl, MAVProxy and ArduPilot write it; anything else at seq
0 is flown, as MAVSDK sends its first waypoint there (frame 6, relative altitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.mission.geo import deg_to_e7
from autopilot.mission.items import registry
from autopilot.mission.items.change_speed import ChangeSpeed, encode_speed
from autopilot.mission.items.kind import SeqMap
from autopilot.mission.items.waypoint import CMD_NAV_WAYPOINT, Waypoint
from autopilot.mission.mav_coding import MavDecoder, MavEncoder
from autopilot.mission.mav_frames import ABSOLUTE_FRAMES, FRAME_GLOBAL, FRAME_NAMES, f32
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission, MissionItem


def is_home_item(item: MavItem) -> bool:
    """True when ``item`` is the home placeholder at seq 0 (QGC/MAVProxy/ArduPilot style)."""
    return item.seq == 0 and item.command == CMD_NAV_WAYPOINT and item.frame in ABSOLUTE_FRAMES


def home_item(home: Home) -> MavItem:
    """The seq-0 home item as QGroundControl and MAVProxy write it (frame 0, AMSL)."""
    return MavItem(seq=0, frame=FRAME_GLOBAL, command=CMD_NAV_WAYPOINT, current=1,
                   x=deg_to_e7(home.lat_deg), y=deg_to_e7(home.lon_deg), z=home.alt_m)


def mission_to_mav_items(
    mission: Mission,
    home: Home,
    frame: str = "global_relative",
    *,
    lissajous: str = "error",
    sample_spacing_m: float = 0.5,
    with_home_item: bool = False,
) -> list[MavItem]:
    """The mission as MAVLink items, seq from 0.

    ``frame``: 'global_relative' (MAV_FRAME_GLOBAL_RELATIVE_ALT, 3), 'global' (AMSL, 0) or
    'local' (MAV_FRAME_LOCAL_NED, 1).  ``lissajous``: 'error' or 'sample' (see
    ``items.lissajous``).  ``with_home_item`` puts the home item at seq 0 as QGC and
    MAVProxy do.
    """
    if frame not in FRAME_NAMES:
        raise ValueError(f"frame must be one of {', '.join(FRAME_NAMES)}, got {frame!r}")
    if lissajous not in ("error", "sample"):
        raise ValueError(f"lissajous must be 'error' or 'sample', got {lissajous!r}")
    enc = MavEncoder(home, FRAME_NAMES[frame], acceptance_radius_m=mission.acceptance_radius_m,
                     cruise_m_s=mission.speed_m_s, lissajous=lissajous,
                     sample_spacing_m=sample_spacing_m)
    if with_home_item:
        enc.items.append(home_item(home))
    encode_speed(enc, mission.speed_m_s)
    first_seq: list[int] = []  # seq of each item's first MAVLink item
    for index, item in enumerate(mission.items):
        first_seq.append(len(enc.items))
        enc.index = index
        registry.kind_of(item).encode(item, enc)
    enc.finish(first_seq)
    return enc.items


def _decode_one(dec: MavDecoder, item: MavItem) -> MissionItem | None:
    """One MavItem as a mission item (None for an item with no effect)."""
    found = registry.command_kind(item.command)
    if found is None or found[0].decode is None:
        supported = ", ".join(f"{c.name} {c.number}" for c in registry.commands() if c.name)
        raise dec.fail(item, f"command {item.command} is not supported (supported: "
                             f"{supported}, and the payload commands DO_SET_SERVO, camera "
                             "and gimbal commands)")
    return found[0].decode(item, dec)


def _resolve(dec: MavDecoder, todo: list[MavItem], decoded: list[MissionItem | None],
             nothing: set[int], first: int) -> list[MissionItem | None]:
    """Items that name others by seq (DO_JUMP), mapped onto the decoded mission's items."""
    index_at: list[int] = []  # the mission index of the first flown item at or after k
    flown = 0
    for k in range(len(todo)):
        index_at.append(flown)
        if k not in nothing:
            flown += 1
    out = list(decoded)
    for k, (item, got) in enumerate(zip(todo, decoded, strict=True)):
        if got is None:
            continue
        resolve = registry.kind_of(got).resolve
        if resolve is not None:
            seqs = SeqMap(first=first, count=len(todo), position=k, index_at=tuple(index_at),
                          flown=flown)
            out[k] = resolve(got, item, seqs, dec)
    return out


@dataclass(frozen=True)
class DecodedItems:
    """What a list of MAVLink items decodes to, and how the items map onto it.

    ``first`` is the index of the first item after a skipped home item (0 or 1);
    ``flies_nothing`` the indices, counted from ``first``, of the items that became no
    mission item (a leading DO_CHANGE_SPEED, which sets ``speed_m_s``, and "no change"
    speed items); ``speed_set`` / ``radius_set`` whether the items set the mission's
    cruise speed and acceptance radius (else it has the defaults).
    """

    mission: Mission
    first: int
    flies_nothing: frozenset[int]
    speed_set: bool
    radius_set: bool


def decode_mav_items(
    items: list[MavItem],
    home: Home,
    name: str = "vehicle",
    *,
    seq0_is_home: bool = True,
    acceptance_radius_m: float = 0.2,
) -> DecodedItems:
    """The mission that ``items`` (in seq order) describe, positions relative to ``home``.

    With ``seq0_is_home`` (default) a home item at seq 0 (see :func:`is_home_item`) is
    skipped.  A leading DO_CHANGE_SPEED becomes the mission's ``speed_m_s`` (else 1 m/s);
    the first waypoint's param2, when > 0, its ``acceptance_radius_m`` (else the given
    default).  Raises MissionCodecError naming the seq of the first item it cannot fly.
    """
    dec = MavDecoder(home)
    first = 1 if seq0_is_home and items and is_home_item(items[0]) else 0
    todo = list(items[first:])
    for item in todo:
        if item.mission_type != 0:
            raise dec.fail(item, f"mission_type {item.mission_type} is not a mission item")
    decoded = [_decode_one(dec, item) for item in todo]
    nothing = {k for k, out in enumerate(decoded) if out is None}
    speed, speed_set = 1.0, bool(decoded) and isinstance(decoded[0], ChangeSpeed)
    if speed_set:
        speed = decoded[0].speed_m_s
        nothing.add(0)
    decoded = _resolve(dec, todo, decoded, nothing, first)
    radius, radius_set = acceptance_radius_m, False
    for k, (item, out) in enumerate(zip(todo, decoded, strict=True)):
        if k not in nothing and isinstance(out, Waypoint) and item.command == CMD_NAV_WAYPOINT:
            if math.isfinite(item.param2) and item.param2 > 0.0:
                radius, radius_set = f32(item.param2), True
            break
    mission = Mission(
        name=name,
        items=tuple(out for k, out in enumerate(decoded) if k not in nothing),
        speed_m_s=speed,
        acceptance_radius_m=radius,
        home=home,
    )
    return DecodedItems(mission, first, frozenset(nothing), speed_set, radius_set)


def mav_items_to_mission(
    items: list[MavItem],
    home: Home,
    name: str = "vehicle",
    *,
    seq0_is_home: bool = True,
    acceptance_radius_m: float = 0.2,
) -> Mission:
    """The mission of :func:`decode_mav_items`, without how the items map onto it."""
    return decode_mav_items(items, home, name, seq0_is_home=seq0_is_home,
                            acceptance_radius_m=acceptance_radius_m).mission
