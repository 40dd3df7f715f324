"""MISSION_ITEM_INT conventions shared by the mission codec and the item kinds: frame
numbers, "unset" coordinates, float32 parameters, MAVLink names, and the codec's error.

No ``MavItem`` here: the item kinds (``autopilot.mission.items``), which the vehicle
imports, speak MAVLink only through the codec's encoder and decoder.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

FRAME_GLOBAL = 0
FRAME_LOCAL_NED = 1
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT = 10
FRAME_GLOBAL_TERRAIN_ALT_INT = 11

ABSOLUTE_FRAMES = (FRAME_GLOBAL, FRAME_GLOBAL_INT)
RELATIVE_FRAMES = (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT)
GLOBAL_FRAMES = ABSOLUTE_FRAMES + RELATIVE_FRAMES + (
    FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT,
)
LOCAL_FRAMES = (1, 4, 7, 8, 9, 12, 20, 21)
"""Frames whose x/y are metres (* 1e4 in MISSION_ITEM_INT)."""

INT32_MAX = 2**31 - 1

FRAME_NAMES = {"global": FRAME_GLOBAL, "global_relative": FRAME_GLOBAL_RELATIVE_ALT,
               "local": FRAME_LOCAL_NED}
"""The frames a mission is encoded in, by the name callers give."""


class MissionCodecError(ValueError):
    """A mission that cannot be converted.

    ``seq`` is the MAVLink item (or None), ``label`` its command name and ``detail`` the
    reason alone, so that file readers can name the item their own way.
    """

    def __init__(self, message: str, *, seq: int | None = None, label: str = "",
                 detail: str = "") -> None:
        super().__init__(message)
        self.seq = seq
        self.label = label
        self.detail = detail or message


def command_name(command: int) -> str:
    """``MAV_CMD_...`` name of a command number, or ``MAV_CMD <n>`` when unknown."""
    entry = mavlink2.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD {command}"


def frame_name(frame: int) -> str:
    """``MAV_FRAME_...`` name of a frame number."""
    entry = mavlink2.enums["MAV_FRAME"].get(frame)
    return entry.name if entry is not None else f"MAV_FRAME {frame}"


def f32(value: float) -> float:
    """The shortest decimal that is the same float32: params travel as float32 on the wire,
    so 0.2 arrives as 0.20000000298...; this gives 0.2 back."""
    if not math.isfinite(value) or abs(value) > 3.0e38:
        return value
    return float(str(np.float32(value)))


def int32(value: float) -> int:
    """A param5/6 as MISSION_ITEM_INT's integer x/y (non-finite: 0)."""
    if not math.isfinite(value):
        return 0
    return int(min(max(round(value), -(2**31)), INT32_MAX))
