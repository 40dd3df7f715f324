"""``spline_waypoint``: a waypoint reached along a smooth curve, held ``hold_s``.

MAVLink: NAV_SPLINE_WAYPOINT (82), param1 hold (s).  Flown as a cubic Hermite curve
from the plan's point; where the next item that moves is a spline waypoint too (and
there is no hold), its end velocity is the Catmull-Rom tangent (this point to the next
at the cruise speed) and it is flown through without stopping; otherwise it ends at rest.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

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
from autopilot.mission.items.pilot import STILL, Pilot, Point
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place, read_non_negative, read_number

CMD_NAV_SPLINE_WAYPOINT = 82


@dataclass(frozen=True)
class SplineWaypoint(MissionItem):
    """A waypoint reached along a smooth curve (NAV_SPLINE_WAYPOINT), held ``hold_s``."""

    north_m: float
    east_m: float
    alt_m: float
    hold_s: float = 0.0


def parse(place: Place, p: Mapping[str, Any]) -> SplineWaypoint:
    return SplineWaypoint(
        north_m=read_number(place, p, "x", required=True),
        east_m=read_number(place, p, "y", required=True),
        alt_m=read_non_negative(place, p, "z", "m", required=True),
        hold_s=read_non_negative(place, p, "hold_s", "s", default=0.0),
    )


def dump(item: SplineWaypoint) -> Pairs:
    pairs: Pairs = [("x", item.north_m), ("y", item.east_m), ("z", item.alt_m)]
    if item.hold_s != 0.0:
        pairs.append(("hold_s", item.hold_s))
    return pairs


def encode(item: SplineWaypoint, enc: ItemEncoder) -> None:
    enc.add(CMD_NAV_SPLINE_WAYPOINT, param1=item.hold_s,
            **enc.position(item.north_m, item.east_m, item.alt_m))


def decode(mav: MavFields, dec: ItemDecoder) -> SplineWaypoint:
    north, east = dec.horizontal(mav, optional=False)
    hold = dec.param(mav, "hold time param1", mav.param1, minimum=0.0, unit="s")
    return SplineWaypoint(north_m=north, east_m=east, alt_m=dec.altitude(mav), hold_s=hold)


def fly(item: SplineWaypoint, pilot: Pilot) -> None:
    """A Hermite curve, flown through when a spline point follows."""
    yaw, vel_start = pilot.begin()
    here = pilot.here
    end: Point = (item.north_m, item.east_m, -item.alt_m)
    after = pilot.next_moving_item() if item.hold_s == 0.0 else None
    vel_end = STILL
    if isinstance(after, SplineWaypoint):
        d = np.subtract((after.north_m, after.east_m, -after.alt_m), here)
        norm = float(np.linalg.norm(d))
        if norm > 1e-6:
            vel_end = tuple(float(v) for v in d / norm * pilot.speed_m_s)
    pilot.spline(here, end, vel_start, vel_end, pilot.speed_m_s, yaw, yaw, item.hold_s)


def row(item: SplineWaypoint) -> Row:
    detail = f"hold {item.hold_s:g} s" if item.hold_s else ""
    return "spline", cell(item.north_m), cell(item.east_m), cell(item.alt_m), detail


KIND = ItemKind(
    key="spline_waypoint", item_type=SplineWaypoint, yaml_keys=("x", "y", "z", "hold_s"),
    yaml_example="{x: 5, y: 0, z: 5}", parse=parse, dump=dump,
    commands=(MavCommand(CMD_NAV_SPLINE_WAYPOINT, "NAV_SPLINE_WAYPOINT", frozenset({2, 3, 4}),
                         POSITION),),
    encode=encode, decode=decode, fly=fly, row=row,
)
