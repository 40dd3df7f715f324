"""``roi_none``: stop pointing at the region of interest.

MAVLink: DO_SET_ROI_NONE (197), frame MISSION (legacy DO_SET_ROI without a location
decodes to it too, ``items.roi``).  Flies nothing (instant): the heading of the moment
stays.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from autopilot.mission.items.kind import (
    NO_POSITION,
    ItemDecoder,
    ItemEncoder,
    ItemKind,
    MavCommand,
    MavFields,
    Pairs,
    Row,
)
from autopilot.mission.items.pilot import Pilot
from autopilot.mission.mav_frames import FRAME_MISSION
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place

CMD_DO_SET_ROI_NONE = 197


@dataclass(frozen=True)
class RoiNone(MissionItem):
    """Stop pointing at the region of interest (DO_SET_ROI_NONE)."""


def parse(place: Place, p: Mapping[str, Any]) -> RoiNone:
    return RoiNone()


def dump(item: RoiNone) -> Pairs:
    return []


def encode(item: RoiNone, enc: ItemEncoder) -> None:
    enc.add(CMD_DO_SET_ROI_NONE, FRAME_MISSION)


def decode(mav: MavFields, dec: ItemDecoder) -> RoiNone:
    return RoiNone()


def fly(item: RoiNone, pilot: Pilot) -> None:
    pilot.clear_roi()


def row(item: RoiNone) -> Row:
    return "roi_none", "-", "-", "-", "ROI cleared"


KIND = ItemKind(
    key="roi_none", item_type=RoiNone, yaml_keys=(), yaml_example="{}", parse=parse, dump=dump,
    commands=(MavCommand(CMD_DO_SET_ROI_NONE, "DO_SET_ROI_NONE", frozenset(range(1, 8)),
                         NO_POSITION),),
    encode=encode, decode=decode, fly=fly, row=row, instant=True,
)
