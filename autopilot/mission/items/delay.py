"""``delay``: hold the current position for ``seconds``.

MAVLink: NAV_DELAY (93), param1 s, param2-4 = -1, frame MISSION; time-of-day delays
(param1 = -1) are refused.  Flown as a hold where the plan stands.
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
from autopilot.mission.yaml_check import Place, read_non_negative

CMD_NAV_DELAY = 93


@dataclass(frozen=True)
class Delay(MissionItem):
    """Hold the current position for ``seconds``."""

    seconds: float


def parse(place: Place, p: Mapping[str, Any]) -> Delay:
    return Delay(seconds=read_non_negative(place, p, "seconds", "s", required=True))


def dump(item: Delay) -> Pairs:
    return [("seconds", item.seconds)]


def encode(item: Delay, enc: ItemEncoder) -> None:
    enc.add(CMD_NAV_DELAY, FRAME_MISSION, param1=item.seconds, param2=-1.0, param3=-1.0,
            param4=-1.0)


def decode(mav: MavFields, dec: ItemDecoder) -> Delay:
    if mav.param1 < 0.0:
        raise dec.fail(mav, "time-of-day delays (param1 = -1) are not supported")
    return Delay(seconds=dec.param(mav, "delay param1", mav.param1, minimum=0.0, unit="s"))


def fly(item: Delay, pilot: Pilot) -> None:
    yaw, _ = pilot.begin()
    pilot.hold(pilot.here, yaw, item.seconds)


def row(item: Delay) -> Row:
    return "delay", "-", "-", "-", f"{item.seconds:g} s"


KIND = ItemKind(
    key="delay", item_type=Delay, yaml_keys=("seconds",), yaml_example="{seconds: 2}",
    parse=parse, dump=dump,
    commands=(MavCommand(CMD_NAV_DELAY, "NAV_DELAY", frozenset({2, 3, 4, 5, 6, 7})),),
    encode=encode, decode=decode, fly=fly, row=row,
)
