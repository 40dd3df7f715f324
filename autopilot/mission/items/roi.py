"""``roi``: point the nose at a location while it is set (a region of interest).

MAVLink: DO_SET_ROI_LOCATION (195) at its point; at 0, 0 (lat/lon) it is roi_none, as
ArduCopter reads it.  Legacy DO_SET_ROI (201) is a roi (param1 = 3 location, or any mode
with a location) or roi_none (param1 = 0, or no location).  Flies nothing (instant):
while it is set, the navigator replaces every segment's heading by the bearing to it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from autopilot.mission.items.kind import (
    OPTIONAL_POSITION,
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
from autopilot.mission.items.pilot import Pilot
from autopilot.mission.items.roi_none import RoiNone
from autopilot.mission.mav_frames import FRAME_MISSION
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place, read_number

CMD_DO_SET_ROI_LOCATION = 195
CMD_DO_SET_ROI = 201
MAV_ROI_NONE, MAV_ROI_LOCATION = 0, 3


@dataclass(frozen=True)
class SetRoi(MissionItem):
    """Point the nose at a location while it is set (DO_SET_ROI_LOCATION)."""

    north_m: float
    east_m: float
    alt_m: float = 0.0


def parse(place: Place, p: Mapping[str, Any]) -> SetRoi:
    return SetRoi(north_m=read_number(place, p, "x", required=True),
                  east_m=read_number(place, p, "y", required=True),
                  alt_m=read_number(place, p, "z", default=0.0))


def dump(item: SetRoi) -> Pairs:
    return [("x", item.north_m), ("y", item.east_m), ("z", item.alt_m)]


def encode(item: SetRoi, enc: ItemEncoder) -> None:
    enc.add(CMD_DO_SET_ROI_LOCATION, **enc.position(item.north_m, item.east_m, item.alt_m))


def decode(mav: MavFields, dec: ItemDecoder) -> SetRoi | RoiNone:
    if mav.command == CMD_DO_SET_ROI and mav.param1 == MAV_ROI_NONE:
        return RoiNone()
    if mav.frame == FRAME_MISSION:
        if mav.command == CMD_DO_SET_ROI:
            return RoiNone()
        raise dec.frame_error(mav)
    north, east = dec.horizontal(mav, optional=True)
    if north is None or east is None:
        return RoiNone()  # a location of 0, 0 cancels the ROI
    alt = dec.altitude(mav) if math.isfinite(mav.z) else 0.0
    return SetRoi(north_m=north, east_m=east, alt_m=alt)


def fly(item: SetRoi, pilot: Pilot) -> None:
    pilot.point_at(item.north_m, item.east_m)


def row(item: SetRoi) -> Row:
    return ("roi", cell(item.north_m), cell(item.east_m), cell(item.alt_m),
            f"ROI at {item.north_m:g}, {item.east_m:g} m, alt {item.alt_m:g} m")


KIND = ItemKind(
    key="roi", item_type=SetRoi, yaml_keys=("x", "y", "z"), yaml_example="{x: 10, y: 0, z: 0}",
    parse=parse, dump=dump,
    commands=(
        MavCommand(CMD_DO_SET_ROI_LOCATION, "DO_SET_ROI_LOCATION", frozenset({1, 2, 3, 4}),
                   POSITION),
        MavCommand(CMD_DO_SET_ROI, "DO_SET_ROI", frozenset({2, 3, 4, 5, 6, 7}),
                   OPTIONAL_POSITION),
    ),
    encode=encode, decode=decode, fly=fly, row=row, instant=True,
)
