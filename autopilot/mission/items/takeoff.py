"""``takeoff``: a vertical climb from the current position to ``z`` m above home.

MAVLink: NAV_TAKEOFF (22), z = altitude; x, y = 0 (from where it is), param4 NaN.
Flown as a line straight up at the climb speed.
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
from autopilot.mission.yaml_check import Place, read_positive

CMD_NAV_TAKEOFF = 22


@dataclass(frozen=True)
class Takeoff(MissionItem):
    """Vertical climb from the current position to ``alt_m`` above home."""

    alt_m: float


def parse(place: Place, p: Mapping[str, Any]) -> Takeoff:
    return Takeoff(alt_m=read_positive(place, p, "z", "m", required=True))


def dump(item: Takeoff) -> Pairs:
    return [("z", item.alt_m)]


def encode(item: Takeoff, enc: ItemEncoder) -> None:
    enc.add(CMD_NAV_TAKEOFF, param4=math.nan, **enc.position(None, None, item.alt_m))


def decode(mav: MavFields, dec: ItemDecoder) -> Takeoff:
    alt = dec.altitude(mav)
    if not alt > 0.0:
        raise dec.fail(mav, f"takeoff altitude must be > 0 m above home, got {alt}")
    return Takeoff(alt_m=alt)


def fly(item: Takeoff, pilot: Pilot) -> None:
    yaw, _ = pilot.begin()
    here = pilot.here
    pilot.line(here, (here[0], here[1], -item.alt_m), pilot.settings.climb_speed_m_s, yaw, yaw)


def row(item: Takeoff) -> Row:
    return "takeoff", "-", "-", cell(item.alt_m), ""


KIND = ItemKind(
    key="takeoff", item_type=Takeoff, yaml_keys=("z",), yaml_example="{z: 5}",
    parse=parse, dump=dump,
    commands=(MavCommand(CMD_NAV_TAKEOFF, "NAV_TAKEOFF", frozenset({1, 2, 3, 4}),
                         OPTIONAL_POSITION),),
    encode=encode, decode=decode, fly=fly, row=row,
)
