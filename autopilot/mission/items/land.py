"""``land``: descend gently at the current (or given) horizontal position and disarm on
touchdown.

MAVLink: NAV_LAND (21) at its point, or x = y = 0 (global frames, ArduPilot's "here") /
INT32_MAX (local frame, MAVLink's "unset") to land where the vehicle is; param4 NaN.
Flown as a line to the point at the present altitude (if given), then the descent.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from autopilot.mission.items.kind import (
    OPTIONAL_POSITION,
    ItemDecoder,
    ItemEncoder,
    ItemKind,
    MavCommand,
    MavFields,
    Pairs,
    Row,
    cell,
)
from autopilot.mission.items.pilot import Pilot
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place, read_number

CMD_NAV_LAND = 21


@dataclass(frozen=True)
class Land(MissionItem):
    """Descend gently at the current (or given) horizontal position, disarm on touchdown."""

    north_m: float | None = None
    east_m: float | None = None


def parse(place: Place, p: Mapping[str, Any]) -> Land:
    if ("x" in p) != ("y" in p):
        missing = "y" if "x" in p else "x"
        raise place.fail(
            f"key '{missing}' is missing (give both x and y to land at a point, "
            "or neither to land where the vehicle is)",
            key=missing,
        )
    return Land(north_m=read_number(place, p, "x"), east_m=read_number(place, p, "y"))


def dump(item: Land) -> Pairs:
    if item.north_m is not None and item.east_m is not None:
        return [("x", item.north_m), ("y", item.east_m)]
    return []


def encode(item: Land, enc: ItemEncoder) -> None:
    enc.add(CMD_NAV_LAND, param4=math.nan, **enc.position(item.north_m, item.east_m, 0.0))


def decode(mav: MavFields, dec: ItemDecoder) -> Land:
    north, east = dec.horizontal(mav, optional=True)
    return Land(north_m=north, east_m=east)


def fly(item: Land, pilot: Pilot) -> None:
    yaw, _ = pilot.begin()
    here = start = pilot.here
    if item.north_m is not None and item.east_m is not None:
        start = (item.north_m, item.east_m, here[2])
        pilot.line(here, start, pilot.speed_m_s, yaw, yaw)
    pilot.land(start, pilot.settings.descent_speed_m_s, yaw)


def row(item: Land) -> Row:
    return "land", cell(item.north_m), cell(item.east_m), "0", ""


KIND = ItemKind(
    key="land", item_type=Land, yaml_keys=("x", "y"), yaml_example="{}",
    parse=parse, dump=dump,
    commands=(MavCommand(CMD_NAV_LAND, "NAV_LAND", frozenset({1, 2, 3, 4}),
                         OPTIONAL_POSITION),),
    encode=encode, decode=decode, fly=fly, row=row,
)
