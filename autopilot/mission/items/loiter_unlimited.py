"""``loiter_unlimited``: fly to a point (none given: where the plan stands) and hold
there until the mission is moved on (a new current item, a mode change).

MAVLink: NAV_LOITER_UNLIM (17) at its point (x = y = 0 / INT32_MAX: "here"), param4 NaN.
Flown as a line at the cruise speed, then a hold that is never reached.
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
from autopilot.mission.items.pilot import Pilot
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place, read_non_negative, read_optional_xy

CMD_NAV_LOITER_UNLIM = 17


@dataclass(frozen=True)
class LoiterUnlimited(MissionItem):
    """Fly to a point (None north/east: where the plan stands) and hold there until the
    mission is moved on (a new current item, a mode change): NAV_LOITER_UNLIM."""

    north_m: float | None
    east_m: float | None
    alt_m: float


def parse(place: Place, p: Mapping[str, Any]) -> LoiterUnlimited:
    north, east = read_optional_xy(place, p, "to loiter at a point")
    return LoiterUnlimited(north_m=north, east_m=east,
                           alt_m=read_non_negative(place, p, "z", "m", required=True))


def dump(item: LoiterUnlimited) -> Pairs:
    return xy_pairs(item.north_m, item.east_m) + [("z", item.alt_m)]


def encode(item: LoiterUnlimited, enc: ItemEncoder) -> None:
    enc.add(CMD_NAV_LOITER_UNLIM, param4=math.nan,
            **enc.position(item.north_m, item.east_m, item.alt_m))


def decode(mav: MavFields, dec: ItemDecoder) -> LoiterUnlimited:
    north, east = dec.horizontal(mav, optional=True)
    return LoiterUnlimited(north_m=north, east_m=east, alt_m=dec.altitude(mav))


def fly(item: LoiterUnlimited, pilot: Pilot) -> None:
    yaw, _ = pilot.begin()
    here = pilot.here
    n, e = (here[0], here[1]) if item.north_m is None else (item.north_m, item.east_m)
    end = (n, e, -item.alt_m)
    pilot.line(here, end, pilot.speed_m_s, yaw, yaw)
    pilot.hold_until_moved_on(end, yaw)


def row(item: LoiterUnlimited) -> Row:
    return ("loiter_unlim", cell(item.north_m), cell(item.east_m), cell(item.alt_m),
            "until moved on")


KIND = ItemKind(
    key="loiter_unlimited", item_type=LoiterUnlimited, yaml_keys=("x", "y", "z"),
    yaml_example="{x: 5, y: 0, z: 5}", parse=parse, dump=dump,
    commands=(MavCommand(CMD_NAV_LOITER_UNLIM, "NAV_LOITER_UNLIM", frozenset({1, 2, 3, 4}),
                         POSITION),),
    encode=encode, decode=decode, fly=fly, row=row,
)
