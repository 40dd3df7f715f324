"""``land_start``: the start of the landing sequence that RTL flies when the mission has
one.

MAVLink: DO_LAND_START (189), frame MISSION.  Flies nothing itself (instant); the
vehicle's RTL looks for it (``autopilot.vehicle.mission``).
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

CMD_DO_LAND_START = 189


@dataclass(frozen=True)
class LandStart(MissionItem):
    """Start of the landing sequence that RTL flies when the mission has one
    (DO_LAND_START); flies nothing itself."""


def parse(place: Place, p: Mapping[str, Any]) -> LandStart:
    return LandStart()


def dump(item: LandStart) -> Pairs:
    return []


def encode(item: LandStart, enc: ItemEncoder) -> None:
    enc.add(CMD_DO_LAND_START, FRAME_MISSION)


def decode(mav: MavFields, dec: ItemDecoder) -> LandStart:
    return LandStart()


def fly(item: LandStart, pilot: Pilot) -> None:
    """Nothing to fly."""


def row(item: LandStart) -> Row:
    return "land_start", "-", "-", "-", "land start"


KIND = ItemKind(
    key="land_start", item_type=LandStart, yaml_keys=(), yaml_example="{}",
    parse=parse, dump=dump,
    commands=(MavCommand(CMD_DO_LAND_START, "DO_LAND_START", frozenset(range(1, 8)),
                         NO_POSITION),),
    encode=encode, decode=decode, fly=fly, row=row, instant=True,
)
