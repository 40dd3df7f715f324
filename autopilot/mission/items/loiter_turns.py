"""``loiter_turns``: circle ``turns`` times about a centre (none given: where the plan
stands).

MAVLink: NAV_LOITER_TURNS (18): param1 turns, param3 radius (m; negative = counter-
clockwise, as ArduCopter; 0 = its default radius), x/y the centre ("here" as for land).
Flown as ArduCopter does, simplified: to the circle's edge nearest the plan's point
(straight ahead when at the centre), then the turns, nose to the centre, at the cruise
speed but at most ``CIRCLE_RATE_DEG_S``; radius 0 is ``DEFAULT_CIRCLE_RADIUS_M``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from autopilot.mission.items.kind import (
    POSITION,
    ItemDecoder,
    ItemEncoder,
    ItemKind,
    MavCommand,
    MavFields,
    Pairs,
    Row,
    cell,
    xy_pairs,
)
from autopilot.mission.items.pilot import Pilot, wrap_angle
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import (
    Place,
    read_bool,
    read_non_negative,
    read_optional_xy,
    read_positive,
)

CMD_NAV_LOITER_TURNS = 18
DEFAULT_CIRCLE_RADIUS_M = 10.0
"""Circle radius (m) of a loiter_turns with radius 0 (ArduCopter's CIRCLE_RADIUS)."""
CIRCLE_RATE_DEG_S = 20.0
"""Fastest turn (deg/s) about a loiter_turns centre (ArduCopter's CIRCLE_RATE default)."""


@dataclass(frozen=True)
class LoiterTurns(MissionItem):
    """Circle ``turns`` times about a centre (None: where the plan stands): NAV_LOITER_TURNS.

    ``radius_m`` 0 means ArduCopter's default circle radius (CIRCLE_RADIUS, 10 m);
    ``clockwise`` seen from above (MAVLink: a negative radius is counter-clockwise).
    """

    north_m: float | None
    east_m: float | None
    alt_m: float
    turns: float
    radius_m: float = 0.0
    clockwise: bool = True


def parse(place: Place, p: Mapping[str, Any]) -> LoiterTurns:
    north, east = read_optional_xy(place, p, "for the centre")
    return LoiterTurns(
        north_m=north, east_m=east, alt_m=read_non_negative(place, p, "z", "m", required=True),
        turns=read_positive(place, p, "turns", "", required=True),
        radius_m=read_non_negative(place, p, "radius_m", "m", default=0.0),
        clockwise=read_bool(place, p, "clockwise", True),
    )


def dump(item: LoiterTurns) -> Pairs:
    pairs = xy_pairs(item.north_m, item.east_m) + [("z", item.alt_m), ("turns", item.turns)]
    if item.radius_m != 0.0:
        pairs.append(("radius_m", item.radius_m))
    if not item.clockwise:
        pairs.append(("clockwise", False))
    return pairs


def encode(item: LoiterTurns, enc: ItemEncoder) -> None:
    radius = item.radius_m if item.clockwise else -item.radius_m
    enc.add(CMD_NAV_LOITER_TURNS, param1=item.turns, param3=radius,
            **enc.position(item.north_m, item.east_m, item.alt_m))


def decode(mav: MavFields, dec: ItemDecoder) -> LoiterTurns:
    north, east = dec.horizontal(mav, optional=True)
    turns = dec.param(mav, "turns param1", mav.param1, minimum=0.0, strict=True)
    radius = dec.param(mav, "radius param3", mav.param3)
    return LoiterTurns(north_m=north, east_m=east, alt_m=dec.altitude(mav), turns=turns,
                       radius_m=abs(radius), clockwise=radius >= 0.0)


def fly(item: LoiterTurns, pilot: Pilot) -> None:
    """To the nearest point of the circle, then the turns."""
    yaw, _ = pilot.begin()
    here = pilot.here
    cn, ce = (here[0], here[1]) if item.north_m is None else (item.north_m, item.east_m)
    r = item.radius_m if item.radius_m > 0.0 else DEFAULT_CIRCLE_RADIUS_M
    dn, de = here[0] - cn, here[1] - ce
    start = math.atan2(de, dn) if math.hypot(dn, de) > 0.1 else yaw
    centre = (cn, ce, -item.alt_m)
    edge = (cn + r * math.cos(start), ce + r * math.sin(start), -item.alt_m)
    speed = min(pilot.speed_m_s, math.radians(CIRCLE_RATE_DEG_S) * r)
    angle = 2.0 * math.pi * item.turns * (1.0 if item.clockwise else -1.0)
    face = yaw + wrap_angle(start + math.pi - yaw)
    pilot.heading_rad = face + angle
    pilot.line(here, edge, pilot.speed_m_s, yaw, face)
    pilot.circle(centre, r, start, angle, speed)


def row(item: LoiterTurns) -> Row:
    radius = (f"{item.radius_m:g} m" if item.radius_m else
              f"{DEFAULT_CIRCLE_RADIUS_M:g} m (CIRCLE_RADIUS)")
    detail = f"{item.turns:g} x {radius}" + ("" if item.clockwise else ", ccw")
    return "loiter_turns", cell(item.north_m), cell(item.east_m), cell(item.alt_m), detail


KIND = ItemKind(
    key="loiter_turns", item_type=LoiterTurns,
    yaml_keys=("x", "y", "z", "turns", "radius_m", "clockwise"),
    yaml_example="{x: 5, y: 0, z: 5, turns: 2, radius_m: 3}", parse=parse, dump=dump,
    commands=(MavCommand(CMD_NAV_LOITER_TURNS, "NAV_LOITER_TURNS", frozenset({2, 4}),
                         POSITION),),
    encode=encode, decode=decode, fly=fly, row=row,
)
