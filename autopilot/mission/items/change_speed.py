"""``change_speed``: set the cruise speed (m/s) of the following legs.

MAVLink: DO_CHANGE_SPEED (178), param1 = 1 (ground speed), param2 m/s, param3 = -1
(throttle unchanged), frame MISSION; the mission's own cruise speed goes first as one
(``encode_speed``).  Decoding accepts param1 0 (airspeed) or 1; param2 = -1 means "no
change" and flies nothing.  Flies nothing itself (instant).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from autopilot.mission.items.kind import (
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
from autopilot.mission.yaml_check import Place, read_positive

CMD_DO_CHANGE_SPEED = 178


@dataclass(frozen=True)
class ChangeSpeed(MissionItem):
    """Set the cruise speed for the following legs (m/s)."""

    speed_m_s: float


def encode_speed(enc: ItemEncoder, speed_m_s: float) -> None:
    """Append a DO_CHANGE_SPEED to ``speed_m_s`` (ground speed, throttle unchanged)."""
    enc.add(CMD_DO_CHANGE_SPEED, FRAME_MISSION, param1=1.0, param2=speed_m_s, param3=-1.0,
            param4=0.0)


def parse(place: Place, p: Mapping[str, Any]) -> ChangeSpeed:
    return ChangeSpeed(speed_m_s=read_positive(place, p, "speed_m_s", "m/s", required=True))


def dump(item: ChangeSpeed) -> Pairs:
    return [("speed_m_s", item.speed_m_s)]


def encode(item: ChangeSpeed, enc: ItemEncoder) -> None:
    encode_speed(enc, item.speed_m_s)
    enc.cruise_m_s = item.speed_m_s


def decode(mav: MavFields, dec: ItemDecoder) -> ChangeSpeed | None:
    if mav.param1 not in (0.0, 1.0):
        raise dec.fail(mav, f"speed type param1 = {mav.param1:g} is not supported "
                            "(0 airspeed or 1 ground speed)")
    if mav.param2 == -1.0:
        return None  # "no change"
    return ChangeSpeed(speed_m_s=dec.param(mav, "speed param2", mav.param2, minimum=0.0,
                                           strict=True, unit="m/s"))


def fly(item: ChangeSpeed, pilot: Pilot) -> None:
    pilot.speed_m_s = item.speed_m_s


def row(item: ChangeSpeed) -> Row:
    return "change_speed", "-", "-", "-", f"{item.speed_m_s:g} m/s"


KIND = ItemKind(
    key="change_speed", item_type=ChangeSpeed, yaml_keys=("speed_m_s",),
    yaml_example="{speed_m_s: 2}", parse=parse, dump=dump,
    commands=(MavCommand(CMD_DO_CHANGE_SPEED, "DO_CHANGE_SPEED", frozenset({3, 4, 5, 6, 7})),),
    encode=encode, decode=decode, fly=fly, row=row, instant=True,
)
