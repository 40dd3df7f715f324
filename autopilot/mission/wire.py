"""MISSION_ITEM_INT / MISSION_ITEM messages <-> ``MavItem``, their validation, and the
mission protocol's retry policy: the wire half of the mission protocol, shared by the
vehicle (``autopilot.mavlink.mission_server``) and the ground station
(``gcs.protocol.mission_client``).

Retry policy (``RETRY_INTERVAL_S``, ``MAX_RETRIES``), the same at both ends. Retries are
counted per item, as the spec counts them: the counter restarts whenever the awaited item
arrives. A request/item round trip over a link that loses a fraction p of the packets
each way fails with q = 1 - (1 - p)^2 (0.51 at 30 %), and an item is abandoned after R
retries with probability q^(R+1). The usual 5 retries give up on 1 item in 57 at 30 %
loss, so a 300-item upload would almost never complete; 32 retries make it 2e-10 per
item. Re-requesting every 0.25 s (PX4's retry interval) keeps the time to give up on a
dead link at about 8 s (ArduPilot's upload timeout) instead of the 50 s that 32 retries
at 1.5 s would take; a re-request that crosses a slow reply only costs a duplicate,
which both ends ignore.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.items.kind import NO_POSITION, POSITION
from autopilot.mission.items.registry import command_kind
from autopilot.mission.mav_item import MavItem

Message = mavlink2.MAVLink_message

MISSION, FENCE, RALLY, ALL_TYPES = 0, 1, 2, 255
ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
GLOBAL_FRAMES = frozenset({0, 3, 5, 6})  # GLOBAL, GLOBAL_RELATIVE_ALT and their _INT twins
LOCAL_FRAMES = frozenset({1})  # LOCAL_NED
SUPPORTED_FRAMES = GLOBAL_FRAMES | LOCAL_FRAMES | {2}  # 2 = MAV_FRAME_MISSION (no position)
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
RETRY_INTERVAL_S = 0.25
MAX_RETRIES = 32


def _scale(frame: int) -> float:
    """MISSION_ITEM_INT x/y per MISSION_ITEM x/y unit: degE7, metres*1e4, or raw."""
    return 1e7 if frame in GLOBAL_FRAMES else 1e4 if frame in LOCAL_FRAMES else 1.0


def check_item(frame: int, command: int, params: Sequence[float]) -> int:
    """MAV_MISSION_RESULT for one item; ``params`` are param1..4, x, y, z as sent.

    The commands, the params where NaN is accepted and whether a position is needed
    are the item kinds' (``autopilot.mission.items.registry``).
    """
    found = command_kind(command)
    if found is None:
        return mavlink2.MAV_MISSION_UNSUPPORTED
    accepts = found[1]
    if frame not in SUPPORTED_FRAMES or (frame == 2 and accepts.position == POSITION):
        return mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
    for i, v in enumerate(params, start=1):
        if math.isinf(v) or (math.isnan(v) and i not in accepts.nan_ok):
            return mavlink2.MAV_MISSION_INVALID_PARAM1 + i - 1
    return ACCEPTED


def _has_position(command: int) -> bool:
    """True when the command's x/y are a position (lat/lon in global frames)."""
    found = command_kind(command)
    return found is not None and found[1].position != NO_POSITION


def _xy(msg: Message) -> tuple[int, int]:
    """x/y as MISSION_ITEM_INT carries them; legacy floats scaled, non-finite to 0."""
    if msg.get_type() != "MISSION_ITEM":
        return msg.x, msg.y
    s = _scale(msg.frame)
    return tuple(round(v * s) if math.isfinite(v) else 0 for v in (msg.x, msg.y))


def check_message(msg: Message) -> int:
    """MAV_MISSION_RESULT for a MISSION_ITEM_INT or legacy MISSION_ITEM, as this vehicle sees it."""
    p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
    result = check_item(msg.frame, msg.command, p)
    if result != ACCEPTED:
        return result
    x, y = _xy(msg)
    is_latlon = msg.frame in GLOBAL_FRAMES and _has_position(msg.command)
    lat_max, lon_max = (900_000_000, 1_800_000_000) if is_latlon else (INT32_MAX, INT32_MAX)
    if not (INT32_MIN <= x <= INT32_MAX and abs(x) <= lat_max):
        return mavlink2.MAV_MISSION_INVALID_PARAM5_X
    if not (INT32_MIN <= y <= INT32_MAX and abs(y) <= lon_max):
        return mavlink2.MAV_MISSION_INVALID_PARAM6_Y
    return ACCEPTED


def decode_item(msg: Message) -> MavItem:
    """MavItem (with the message's mission_type) from a MISSION_ITEM_INT or legacy
    MISSION_ITEM, without judging it."""
    x, y = _xy(msg)
    return MavItem(
        seq=msg.seq, frame=msg.frame, command=msg.command, current=msg.current,
        autocontinue=msg.autocontinue, param1=msg.param1, param2=msg.param2,
        param3=msg.param3, param4=msg.param4, x=x, y=y, z=msg.z,
        mission_type=getattr(msg, "mission_type", MISSION),
    )  # fmt: skip


def item_to_message(
    mav: mavlink2.MAVLink, item: MavItem, target: tuple[int, int], legacy: bool = False
) -> Message:
    """Encode ``item`` as MISSION_ITEM_INT, or as legacy MISSION_ITEM (float x/y), with
    the item's mission_type."""
    head = (*target, item.seq, item.frame, item.command, item.current, item.autocontinue)
    params = (item.param1, item.param2, item.param3, item.param4)
    if legacy:
        s = _scale(item.frame)
        return mav.mission_item_encode(*head, *params, item.x / s, item.y / s, item.z,
                                       item.mission_type)
    return mav.mission_item_int_encode(*head, *params, item.x, item.y, item.z,
                                       item.mission_type)
