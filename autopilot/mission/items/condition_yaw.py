"""``condition_yaw``: turn to a heading (absolute, 0 north) or by an offset (``relative``).

MAVLink: CONDITION_YAW (115), frame MISSION: param1 angle (deg), param2 rate (deg/s),
param3 direction (-1, 0, 1), param4 relative (1) or absolute (0).  Flown as a turn on
the spot, as ArduCopter's AutoYaw::set_fixed_yaw works it out (the legs here are rest to
rest, so the turn happens where ArduCopter would start it), reached when the heading
is; rate 0 is ``DEFAULT_YAW_RATE_DEG_S``.  It ends a region of interest.
"""

from __future__ import annotations

import math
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
from autopilot.mission.items.pilot import DEFAULT_YAW_RATE_DEG_S, Pilot, wrap_angle
from autopilot.mission.mav_frames import FRAME_MISSION
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place, read_bool, read_non_negative, read_number

CMD_CONDITION_YAW = 115


@dataclass(frozen=True)
class ConditionYaw(MissionItem):
    """Turn to a heading (CONDITION_YAW): ``angle_deg`` absolute (0 north) or, with
    ``relative``, an offset; ``rate_deg_s`` 0 = default rate; ``direction`` -1 counter-
    clockwise, 0 shortest (absolute only), 1 clockwise."""

    angle_deg: float
    rate_deg_s: float = 0.0
    direction: int = 0
    relative: bool = False


def parse(place: Place, p: Mapping[str, Any]) -> ConditionYaw:
    direction = read_number(place, p, "direction", default=0.0,
                            check=lambda v: v in (-1, 0, 1),
                            rule="-1 (counter-clockwise), 0 (shortest) or 1 (clockwise)")
    return ConditionYaw(
        angle_deg=read_number(place, p, "angle_deg", required=True),
        rate_deg_s=read_non_negative(place, p, "rate_deg_s", "deg/s", default=0.0),
        direction=int(direction), relative=read_bool(place, p, "relative", False),
    )


def dump(item: ConditionYaw) -> Pairs:
    pairs: Pairs = [("angle_deg", item.angle_deg)]
    if item.rate_deg_s != 0.0:
        pairs.append(("rate_deg_s", item.rate_deg_s))
    if item.direction != 0:
        pairs.append(("direction", float(item.direction)))
    if item.relative:
        pairs.append(("relative", True))
    return pairs


def encode(item: ConditionYaw, enc: ItemEncoder) -> None:
    enc.add(CMD_CONDITION_YAW, FRAME_MISSION, param1=item.angle_deg, param2=item.rate_deg_s,
            param3=float(item.direction), param4=1.0 if item.relative else 0.0)


def decode(mav: MavFields, dec: ItemDecoder) -> ConditionYaw:
    angle = dec.param(mav, "angle param1", mav.param1)
    rate = dec.param(mav, "rate param2", mav.param2, minimum=0.0, unit="deg/s")
    if mav.param3 not in (-1.0, 0.0, 1.0):
        raise dec.fail(mav, f"direction param3 must be -1, 0 or 1, got {mav.param3}")
    if mav.param4 not in (0.0, 1.0):
        raise dec.fail(mav, f"relative param4 must be 0 or 1, got {mav.param4}")
    return ConditionYaw(angle_deg=angle, rate_deg_s=rate, direction=int(mav.param3),
                        relative=mav.param4 == 1.0)


def fly(item: ConditionYaw, pilot: Pilot) -> None:
    """The turn, as ArduCopter's AutoYaw::set_fixed_yaw works it out."""
    yaw, _ = pilot.begin()
    pilot.clear_roi()
    angle = math.radians(item.angle_deg)
    if item.relative:
        turn = (item.direction or 1) * angle
    else:
        turn = wrap_angle(angle - yaw)
        if item.direction > 0 and turn < 0.0:
            turn += 2.0 * math.pi
        elif item.direction < 0 and turn > 0.0:
            turn -= 2.0 * math.pi
    rate = math.radians(item.rate_deg_s if item.rate_deg_s > 0.0 else DEFAULT_YAW_RATE_DEG_S)
    pilot.heading_rad = yaw + turn
    if abs(turn) >= 1e-9:
        pilot.turn(pilot.here, yaw, turn, rate)


def row(item: ConditionYaw) -> Row:
    if item.relative:
        turn = " ccw" if item.direction < 0 else " cw" if item.direction > 0 else ""
        text = f"yaw by {item.angle_deg:g} deg{turn}"
    else:
        text = f"yaw to {item.angle_deg:g} deg"
    detail = text + (f" at {item.rate_deg_s:g} deg/s" if item.rate_deg_s else "")
    return "yaw", "-", "-", "-", detail


KIND = ItemKind(
    key="condition_yaw", item_type=ConditionYaw,
    yaml_keys=("angle_deg", "rate_deg_s", "direction", "relative"),
    yaml_example="{angle_deg: 90}", parse=parse, dump=dump,
    commands=(MavCommand(CMD_CONDITION_YAW, "CONDITION_YAW", frozenset({5, 6, 7}),
                         NO_POSITION),),
    encode=encode, decode=decode, fly=fly, row=row,
)
