"""``command``: a payload command stored and passed (camera, gimbal, servo, relay).

MAV_CMD ``id`` (one of ``PAYLOAD_COMMANDS``) with its seven parameters as MAVLink
numbers them (param5-7 = x, y, z; ``.nan`` is MAVLink's "unset").  MAVLink: the command
itself, param1-4, x = round(param5), y = round(param6), z = param7, frame MISSION.
Flies nothing (instant); the vehicle acts on DO_SET_SERVO (``autopilot.vehicle.mission``)
and reports the others reached without hardware, as ArduCopter does.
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
    is_number,
)
from autopilot.mission.items.pilot import Pilot
from autopilot.mission.mav_frames import FRAME_MISSION, command_name, f32, int32
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place, read_number, read_whole

PAYLOAD_COMMANDS = frozenset({
    181, 182, 183, 184,  # DO_SET_RELAY, DO_REPEAT_RELAY, DO_SET_SERVO, DO_REPEAT_SERVO
    202, 203,  # DO_DIGICAM_CONFIGURE, DO_DIGICAM_CONTROL
    204, 205,  # DO_MOUNT_CONFIGURE, DO_MOUNT_CONTROL
    206, 214,  # DO_SET_CAM_TRIGG_DIST, DO_SET_CAM_TRIGG_INTERVAL
    530, 531, 532,  # SET_CAMERA_MODE, _ZOOM, _FOCUS
    1000, 1001,  # DO_GIMBAL_MANAGER_PITCHYAW, _CONFIGURE
    2000, 2001, 2500, 2501,  # IMAGE_START/STOP_CAPTURE, VIDEO_START/STOP_CAPTURE
})
"""Payload commands stored and reported reached without hardware (as ArduCopter does)."""
PAYLOAD_KINDS = {183: "servo", 184: "servo", 181: "relay", 182: "relay", 203: "camera",
                 206: "camera", 2000: "camera", 2001: "camera", 2500: "camera",
                 2501: "camera", 205: "gimbal", 1000: "gimbal", 211: "gripper"}
"""Short kind names of payload commands (MAV_CMD ids) in the mission table."""


@dataclass(frozen=True)
class Command(MissionItem):
    """A payload command stored and passed (camera, gimbal, servo, relay): MAV_CMD
    ``command`` with its seven parameters as MAVLink numbers them (param5-7 = x, y, z).
    Only DO_SET_SERVO acts here (on the servo outputs); the others fly nothing."""

    command: int
    params: tuple[float, float, float, float, float, float, float] = (0.0,) * 7


def parse(place: Place, p: Mapping[str, Any]) -> Command:
    known = ", ".join(str(c) for c in sorted(PAYLOAD_COMMANDS))
    cmd = read_whole(place, p, "id", required=True, minimum=0)
    if cmd not in PAYLOAD_COMMANDS:
        raise place.fail(f"key 'id': command {cmd} is not a payload command this vehicle "
                         f"passes (known: {known})", key="id")
    params = tuple(_command_param(place, p, f"param{k}") for k in range(1, 8))
    return Command(command=cmd, params=params)


def _command_param(place: Place, p: Mapping[str, Any], key: str) -> float:
    """A payload command's parameter: a number, or .nan (MAVLink's "unset")."""
    value = p.get(key, 0.0)
    if isinstance(value, float) and math.isnan(value):
        return value
    return read_number(place, p, key, default=0.0)


def dump(item: Command) -> Pairs:
    pairs: Pairs = [("id", float(item.command))]
    pairs += [(f"param{k + 1}", v) for k, v in enumerate(item.params) if v != 0.0]
    return pairs


def encode(item: Command, enc: ItemEncoder) -> None:
    p = item.params
    enc.add(item.command, FRAME_MISSION, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
            x=int32(p[4]), y=int32(p[5]), z=p[6])


def decode(mav: MavFields, dec: ItemDecoder) -> Command:
    return Command(command=mav.command, params=(
        f32(mav.param1), f32(mav.param2), f32(mav.param3), f32(mav.param4),
        float(mav.x), float(mav.y), f32(mav.z)))


def fly(item: Command, pilot: Pilot) -> None:
    """Nothing to fly."""


def command_detail(command: int, p: tuple[float, ...]) -> str:
    """A payload command in words: 'servo 9 = 1900 us', 'camera every 5 m', ..."""
    if command == 183:
        return f"servo {p[0]:g} = {p[1]:g} us"
    if command == 184:
        return f"servo {p[0]:g} = {p[1]:g} us x{p[2]:g}, every {p[3]:g} s"
    if command == 181:
        return f"relay {p[0]:g} {'on' if p[1] else 'off'}"
    if command == 182:
        return f"relay {p[0]:g} toggled x{p[1]:g}, every {p[2]:g} s"
    if command == 203:
        return "camera shutter" if p[4] else "camera control"
    if command == 206:
        return f"camera every {p[0]:g} m" if p[0] else "camera distance trigger off"
    if command == 2000:
        count = "until stopped" if not p[2] else f"{p[2]:g} images"
        return f"camera capture, {count}, every {p[1]:g} s"
    if command in (2001, 2501):
        return "camera stop"
    if command == 2500:
        return "video start"
    if command == 205:
        return f"gimbal pitch {p[0]:g}, roll {p[1]:g}, yaw {p[2]:g} deg"
    if command == 1000:
        return f"gimbal pitch {p[0]:g}, yaw {p[1]:g} deg"
    if command == 211:
        return f"gripper {p[0]:g} {'grab' if p[1] else 'release'}"
    shown = ", ".join(f"{v:g}" for v in p if is_number(v))
    return f"{command_name(command).removeprefix('MAV_CMD_')} ({shown})"


def row(item: Command) -> Row:
    kind = PAYLOAD_KINDS.get(item.command, "command")
    return kind, "-", "-", "-", command_detail(item.command, tuple(item.params))


KIND = ItemKind(
    key="command", item_type=Command,
    yaml_keys=("id", "param1", "param2", "param3", "param4", "param5", "param6", "param7"),
    yaml_example="{id: 206, param1: 25}", parse=parse, dump=dump,
    commands=tuple(MavCommand(c, "", frozenset(range(1, 8)), NO_POSITION)
                   for c in sorted(PAYLOAD_COMMANDS)),
    encode=encode, decode=decode, fly=fly, row=row, instant=True,
)
