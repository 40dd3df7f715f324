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

from autopilot.mission.mav_item import MavItem

Message = mavlink2.MAVLink_message

MISSION, FENCE, RALLY, ALL_TYPES = 0, 1, 2, 255
ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
GLOBAL_FRAMES = frozenset({0, 3, 5, 6})  # GLOBAL, GLOBAL_RELATIVE_ALT and their _INT twins
LOCAL_FRAMES = frozenset({1})  # LOCAL_NED
SUPPORTED_FRAMES = GLOBAL_FRAMES | LOCAL_FRAMES | {2}  # 2 = MAV_FRAME_MISSION (no position)
# Supported commands -> params (1..7) where NaN is accepted: MAVLink gives NaN a meaning there
# ("keep current"/default), or the param is empty/reserved or unused by a multicopter.
_ALL = frozenset(range(1, 8))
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
NAN_OK: dict[int, frozenset[int]] = {
    16: frozenset({3, 4}),  # NAV_WAYPOINT: pass-by radius (fixed wing), yaw
    17: frozenset({1, 2, 3, 4}),  # NAV_LOITER_UNLIM: empty, empty, radius (fixed wing), yaw
    18: frozenset({2, 4}),  # NAV_LOITER_TURNS: empty, xtrack/yaw
    19: frozenset({2, 3, 4}),  # NAV_LOITER_TIME: heading-required, radius, xtrack (fixed wing)
    20: _ALL,  # NAV_RETURN_TO_LAUNCH: all empty
    21: frozenset({1, 2, 3, 4}),  # NAV_LAND: abort alt, land mode, empty, yaw
    22: frozenset({1, 2, 3, 4}),  # NAV_TAKEOFF: pitch (fixed wing), empty, empty, yaw
    82: frozenset({2, 3, 4}),  # NAV_SPLINE_WAYPOINT: empty
    93: frozenset({2, 3, 4, 5, 6, 7}),  # NAV_DELAY: time-of-day fields, empty
    115: frozenset({5, 6, 7}),  # CONDITION_YAW: empty
    177: frozenset({3, 4, 5, 6, 7}),  # DO_JUMP: empty
    178: frozenset({3, 4, 5, 6, 7}),  # DO_CHANGE_SPEED: throttle, reserved, empty
    189: _ALL,  # DO_LAND_START: empty; x/y/z only select a sequence (fixed wing)
    195: frozenset({1, 2, 3, 4}),  # DO_SET_ROI_LOCATION: gimbal id, empty
    197: _ALL,  # DO_SET_ROI_NONE: gimbal id, empty
    201: frozenset({2, 3, 4, 5, 6, 7}),  # DO_SET_ROI (legacy): index, id, empty; no location
} | dict.fromkeys(PAYLOAD_COMMANDS, _ALL)
NEEDS_POSITION = frozenset({16, 17, 18, 19, 82, 195})  # meaningless in MAV_FRAME_MISSION
POSITIONAL = frozenset({16, 17, 18, 19, 21, 22, 82, 195, 201})  # x/y are lat/lon (global)
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
RETRY_INTERVAL_S = 0.25
MAX_RETRIES = 32


def _scale(frame: int) -> float:
    """MISSION_ITEM_INT x/y per MISSION_ITEM x/y unit: degE7, metres*1e4, or raw."""
    return 1e7 if frame in GLOBAL_FRAMES else 1e4 if frame in LOCAL_FRAMES else 1.0


def check_item(frame: int, command: int, params: Sequence[float]) -> int:
    """MAV_MISSION_RESULT for one item; ``params`` are param1..4, x, y, z as sent."""
    if command not in NAN_OK:
        return mavlink2.MAV_MISSION_UNSUPPORTED
    if frame not in SUPPORTED_FRAMES or (frame == 2 and command in NEEDS_POSITION):
        return mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
    for i, v in enumerate(params, start=1):
        if math.isinf(v) or (math.isnan(v) and i not in NAN_OK[command]):
            return mavlink2.MAV_MISSION_INVALID_PARAM1 + i - 1
    return ACCEPTED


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
    is_latlon = msg.frame in GLOBAL_FRAMES and msg.command in POSITIONAL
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
