"""``waypoint``: fly a smooth leg to a point and hold there ``hold_s`` seconds.

MAVLink: NAV_WAYPOINT (16): param1 hold (s), param2 the mission's acceptance radius (m),
param4 yaw (deg, NaN = keep heading); ``step`` has no MAVLink form and is dropped.
NAV_LOITER_TIME (19) decodes as a waypoint with a hold.  Flown as a line at the cruise
speed (``step``: the paper's raw step setpoint), turning to ``yaw_deg`` on the way.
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
)
from autopilot.mission.items.pilot import Pilot, Point
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place, read_bool, read_non_negative, read_number

CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_TIME = 19


@dataclass(frozen=True)
class Waypoint(MissionItem):
    """Fly a smooth leg to a point; hold there ``hold_s`` seconds.

    ``yaw_deg`` None keeps the current heading.  ``step`` True uses the paper's raw
    step setpoint instead of the smooth cruise-speed profile.
    """

    north_m: float
    east_m: float
    alt_m: float
    hold_s: float = 0.0
    yaw_deg: float | None = None
    step: bool = False


def parse(place: Place, p: Mapping[str, Any]) -> Waypoint:
    return Waypoint(
        north_m=read_number(place, p, "x", required=True),
        east_m=read_number(place, p, "y", required=True),
        alt_m=read_non_negative(place, p, "z", "m", required=True),
        hold_s=read_non_negative(place, p, "hold_s", "s", default=0.0),
        yaw_deg=read_number(place, p, "yaw_deg", default=None),
        step=read_bool(place, p, "step", False),
    )


def dump(item: Waypoint) -> Pairs:
    pairs: Pairs = [("x", item.north_m), ("y", item.east_m), ("z", item.alt_m)]
    if item.hold_s != 0.0:
        pairs.append(("hold_s", item.hold_s))
    if item.yaw_deg is not None:
        pairs.append(("yaw_deg", item.yaw_deg))
    if item.step:
        pairs.append(("step", True))
    return pairs


def encode(item: Waypoint, enc: ItemEncoder) -> None:
    yaw = math.nan if item.yaw_deg is None else item.yaw_deg
    enc.add(CMD_NAV_WAYPOINT, param1=item.hold_s, param2=enc.acceptance_radius_m,
            param4=yaw, **enc.position(item.north_m, item.east_m, item.alt_m))


def decode(mav: MavFields, dec: ItemDecoder) -> Waypoint:
    north, east = dec.horizontal(mav, optional=False)
    hold = dec.param(mav, "hold time param1", mav.param1, minimum=0.0, unit="s")
    yaw = None
    if mav.command == CMD_NAV_WAYPOINT and not math.isnan(mav.param4):
        yaw = dec.param(mav, "yaw param4", mav.param4)
    alt = dec.altitude(mav)
    return Waypoint(north_m=north, east_m=east, alt_m=alt, hold_s=hold, yaw_deg=yaw)


def fly(item: Waypoint, pilot: Pilot) -> None:
    yaw, _ = pilot.begin()
    end: Point = (item.north_m, item.east_m, -item.alt_m)
    new_yaw = yaw if item.yaw_deg is None else math.radians(item.yaw_deg)
    pilot.heading_rad = new_yaw
    if item.step:
        pilot.step(end, new_yaw, item.hold_s)
    else:
        pilot.line(pilot.here, end, pilot.speed_m_s, yaw, new_yaw, item.hold_s)


def row(item: Waypoint) -> Row:
    extra = []
    if item.hold_s:
        extra.append(f"hold {item.hold_s:g} s")
    if item.yaw_deg is not None:
        extra.append(f"yaw {item.yaw_deg:g}")
    if item.step:
        extra.append("step")
    return "waypoint", cell(item.north_m), cell(item.east_m), cell(item.alt_m), ", ".join(extra)


KIND = ItemKind(
    key="waypoint", item_type=Waypoint, yaml_keys=("x", "y", "z", "hold_s", "yaw_deg", "step"),
    yaml_example="{x: 5, y: 0, z: 5}", parse=parse, dump=dump,
    commands=(
        MavCommand(CMD_NAV_WAYPOINT, "NAV_WAYPOINT", frozenset({3, 4}), POSITION),
        MavCommand(CMD_NAV_LOITER_TIME, "NAV_LOITER_TIME", frozenset({2, 3, 4}), POSITION),
    ),
    encode=encode, decode=decode, fly=fly, row=row,
)
