"""Mission items <-> MAVLink mission items (MISSION_ITEM_INT fields, as ``MavItem``).

Encoding (``mission_to_mav_items``):

- takeoff -> MAV_CMD_NAV_TAKEOFF (22), z = altitude; x, y = 0 (current position).
- waypoint -> MAV_CMD_NAV_WAYPOINT (16): param1 hold (s), param2 the mission's acceptance
  radius (m), param4 yaw (deg, NaN = keep heading).  ``step`` has no MAVLink form and
  is dropped.
- land -> MAV_CMD_NAV_LAND (21) at its point, or x = y = 0 (global frames, ArduPilot's
  "here") / INT32_MAX (local frame, MAVLink's "unset") to land where the vehicle is.
- rtl -> MAV_CMD_NAV_RETURN_TO_LAUNCH (20), delay -> MAV_CMD_NAV_DELAY (93, param1 s,
  param2-4 = -1), change_speed -> MAV_CMD_DO_CHANGE_SPEED (178, param1 = 1 ground
  speed, param2 m/s, param3 = -1 throttle unchanged); these three in MAV_FRAME_MISSION.
- loiter_unlimited -> NAV_LOITER_UNLIM (17) at its point (x = y = 0 / INT32_MAX: "here").
- loiter_turns -> NAV_LOITER_TURNS (18): param1 turns, param3 radius (m; negative =
  counter-clockwise, as ArduCopter; 0 = its default radius), x/y the centre ("here" as
  for land).
- spline_waypoint -> NAV_SPLINE_WAYPOINT (82): param1 hold (s).
- condition_yaw -> CONDITION_YAW (115): param1 angle (deg), param2 rate (deg/s), param3
  direction (-1, 0, 1), param4 relative (1) or absolute (0).
- roi -> DO_SET_ROI_LOCATION (195) at its point; roi_none -> DO_SET_ROI_NONE (197).
- jump -> DO_JUMP (177): param1 the target item's seq, param2 the repeat count (-1 for
  ever).  land_start -> DO_LAND_START (189).
- command (payload: camera, gimbal, servo, relay; ``wire.PAYLOAD_COMMANDS``) -> its
  command with param1-4, x = round(param5), y = round(param6), z = param7.  These and
  the other position-less commands go in MAV_FRAME_MISSION.
- The mission's cruise speed goes first as a DO_CHANGE_SPEED (after home, if any).
- lissajous has no single MAVLink item: it is an error unless ``lissajous='sample'``,
  which sends the curve as waypoints at equal path-length steps of at most
  ``sample_spacing_m`` (default 0.5 m; first point = start of the curve, reached at
  cruise speed, last point = its end), flown at the curve's mean speed (a
  DO_CHANGE_SPEED before the samples and one restoring the cruise speed after).

Decoding (``mav_items_to_mission``) accepts frames GLOBAL (0) and GLOBAL_INT (5) with
AMSL altitude (alt above home = z - home.alt_m), GLOBAL_RELATIVE_ALT (3) and its _INT
twin (6), LOCAL_NED (1: x, y are metres * 1e4 north/east of home, z is down) and MISSION
(2, for commands without a position); NAV_LOITER_TIME (19) becomes a waypoint with a
hold.  A leading DO_CHANGE_SPEED sets the mission's cruise speed.  DO_JUMP's target
seq becomes the index of the item it names (a placeholder's: the next flown item; the
home item's: the first); legacy DO_SET_ROI (201) is a roi (param1 = 3 location, or any
mode with a location) or roi_none (param1 = 0, or no location).  DO_SET_ROI_LOCATION at
0, 0 (lat/lon) is roi_none, as ArduCopter reads it.

Seq 0 is home (and skipped) when it is a NAV_WAYPOINT in an absolute-altitude global
frame (0 or 5), as QGroundControl, MAVProxy and ArduPilot write it; anything else at seq
0 is flown, as MAVSDK sends its first waypoint there (frame 6, relative altitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from autopilot.mission.geo import deg_to_e7, e7_to_deg, global_to_local, local_to_global
from autopilot.mission.lissajous import lissajous_curve
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import (
    ChangeSpeed,
    Command,
    ConditionYaw,
    Delay,
    Home,
    Jump,
    Land,
    LandStart,
    Lissajous,
    LoiterTurns,
    LoiterUnlimited,
    Mission,
    MissionItem,
    ReturnToLaunch,
    RoiNone,
    SetRoi,
    SplineWaypoint,
    Takeoff,
    Waypoint,
)
from autopilot.mission.wire import PAYLOAD_COMMANDS

CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_UNLIM = 17
CMD_NAV_LOITER_TURNS = 18
CMD_NAV_LOITER_TIME = 19
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_NAV_SPLINE_WAYPOINT = 82
CMD_NAV_DELAY = 93
CMD_CONDITION_YAW = 115
CMD_DO_JUMP = 177
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_SERVO = 183
CMD_DO_LAND_START = 189
CMD_DO_SET_ROI_LOCATION = 195
CMD_DO_SET_ROI_NONE = 197
CMD_DO_SET_ROI = 201
MAV_ROI_NONE, MAV_ROI_LOCATION = 0, 3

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

COMMAND_NAMES = {
    CMD_NAV_WAYPOINT: "NAV_WAYPOINT",
    CMD_NAV_LOITER_TIME: "NAV_LOITER_TIME",
    CMD_NAV_RETURN_TO_LAUNCH: "NAV_RETURN_TO_LAUNCH",
    CMD_NAV_LAND: "NAV_LAND",
    CMD_NAV_TAKEOFF: "NAV_TAKEOFF",
    CMD_NAV_DELAY: "NAV_DELAY",
    CMD_DO_CHANGE_SPEED: "DO_CHANGE_SPEED",
    CMD_NAV_LOITER_UNLIM: "NAV_LOITER_UNLIM",
    CMD_NAV_LOITER_TURNS: "NAV_LOITER_TURNS",
    CMD_NAV_SPLINE_WAYPOINT: "NAV_SPLINE_WAYPOINT",
    CMD_CONDITION_YAW: "CONDITION_YAW",
    CMD_DO_JUMP: "DO_JUMP",
    CMD_DO_LAND_START: "DO_LAND_START",
    CMD_DO_SET_ROI_LOCATION: "DO_SET_ROI_LOCATION",
    CMD_DO_SET_ROI_NONE: "DO_SET_ROI_NONE",
    CMD_DO_SET_ROI: "DO_SET_ROI",
}
"""The commands this vehicle flies (the payload commands, ``wire.PAYLOAD_COMMANDS``, are
stored and passed besides)."""

MAX_SAMPLED_ITEMS = 2000
"""Largest number of waypoints one sampled Lissajous may become."""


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


def is_home_item(item: MavItem) -> bool:
    """True when ``item`` is the home placeholder at seq 0 (QGC/MAVProxy/ArduPilot style)."""
    return item.seq == 0 and item.command == CMD_NAV_WAYPOINT and item.frame in ABSOLUTE_FRAMES


def home_item(home: Home) -> MavItem:
    """The seq-0 home item as QGroundControl and MAVProxy write it (frame 0, AMSL)."""
    return MavItem(seq=0, frame=FRAME_GLOBAL, command=CMD_NAV_WAYPOINT, current=1,
                   x=deg_to_e7(home.lat_deg), y=deg_to_e7(home.lon_deg), z=home.alt_m)


def command_name(command: int) -> str:
    """``MAV_CMD_...`` name of a command number, or ``MAV_CMD <n>`` when unknown."""
    try:
        from pymavlink.dialects.v20 import ardupilotmega as mavlink2

        return mavlink2.enums["MAV_CMD"][command].name
    except (ImportError, KeyError):
        return f"MAV_CMD {command}"


def frame_name(frame: int) -> str:
    """``MAV_FRAME_...`` name of a frame number."""
    try:
        from pymavlink.dialects.v20 import ardupilotmega as mavlink2

        return mavlink2.enums["MAV_FRAME"][frame].name
    except (ImportError, KeyError):
        return f"MAV_FRAME {frame}"


# --------------------------------------------------------------------------- encoding


class _Encoder:
    """Builds MavItems for one frame; positions from local metres."""

    def __init__(self, home: Home, frame: int) -> None:
        self.home = home
        self.frame = frame
        self.items: list[MavItem] = []

    def add(self, command: int, frame: int | None = None, **fields: float | int) -> None:
        self.items.append(MavItem(seq=len(self.items), frame=self.frame if frame is None
                                  else frame, command=command, **fields))

    def position(self, north_m: float | None, east_m: float | None, alt_m: float
                 ) -> dict[str, float | int]:
        """x, y, z fields for a local point (None north/east = current position)."""
        if self.frame == FRAME_LOCAL_NED:
            if north_m is None or east_m is None:
                return {"x": INT32_MAX, "y": INT32_MAX, "z": 0.0 - alt_m}
            x, y = int(round(north_m * 1e4)), int(round(east_m * 1e4))
            return {"x": x, "y": y, "z": 0.0 - alt_m}
        z = alt_m + self.home.alt_m if self.frame == FRAME_GLOBAL else alt_m
        if north_m is None or east_m is None:
            return {"x": 0, "y": 0, "z": z}
        lat, lon = local_to_global(north_m, east_m, self.home)
        return {"x": deg_to_e7(lat), "y": deg_to_e7(lon), "z": z}

    def speed(self, speed_m_s: float) -> None:
        self.add(CMD_DO_CHANGE_SPEED, FRAME_MISSION, param1=1.0, param2=speed_m_s,
                 param3=-1.0, param4=0.0)


def lissajous_point(item: Lissajous, t_s: float) -> tuple[float, float]:
    """(north_m, east_m) of the curve ``t_s`` seconds of curve time after its start."""
    north, east, _down = lissajous_curve(item).point(t_s)
    return north, east


def sample_lissajous(item: Lissajous, spacing_m: float) -> list[tuple[float, float]]:
    """Points of the curve at equal path-length steps of at most ``spacing_m``.

    The first point is the curve's start (t = 0), the last its end (t = duration_s);
    there are ``ceil(path_length / spacing_m)`` steps between them.
    """
    if not (spacing_m > 0.0 and math.isfinite(spacing_m)):
        raise ValueError(f"sample spacing must be > 0 m, got {spacing_m}")
    t, s = _arc_table(item)
    steps = max(1, math.ceil(s[-1] / spacing_m))
    targets = np.linspace(0.0, s[-1], steps + 1)
    times = np.interp(targets, s, t)
    times[0], times[-1] = 0.0, item.duration_s
    return [lissajous_point(item, float(tk)) for tk in times]


def _arc_table(item: Lissajous, steps: int = 20000) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and path length travelled by then (m) on a fine grid."""
    t = np.linspace(0.0, item.duration_s, steps + 1)
    x, y = lissajous_curve(item).path(t)
    s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))))
    return t, s


def path_length(item: Lissajous) -> float:
    """Length (m) of the curve's horizontal path over its duration."""
    return float(_arc_table(item)[1][-1])


def mission_to_mav_items(
    mission: Mission,
    home: Home,
    frame: str = "global_relative",
    *,
    lissajous: str = "error",
    sample_spacing_m: float = 0.5,
    with_home_item: bool = False,
) -> list[MavItem]:
    """The mission as MAVLink items, seq from 0.

    ``frame``: 'global_relative' (MAV_FRAME_GLOBAL_RELATIVE_ALT, 3), 'global' (AMSL, 0) or
    'local' (MAV_FRAME_LOCAL_NED, 1).  ``lissajous``: 'error' or 'sample' (see module
    doc).  ``with_home_item`` puts the home item at seq 0 as QGC and MAVProxy do.
    """
    if frame not in FRAME_NAMES:
        raise ValueError(f"frame must be one of {', '.join(FRAME_NAMES)}, got {frame!r}")
    if lissajous not in ("error", "sample"):
        raise ValueError(f"lissajous must be 'error' or 'sample', got {lissajous!r}")
    enc = _Encoder(home, FRAME_NAMES[frame])
    if with_home_item:
        enc.items.append(home_item(home))
    enc.speed(mission.speed_m_s)
    speed = mission.speed_m_s
    first_seq: list[int] = []  # seq of each item's first MAVLink item
    jumps: list[tuple[int, Jump]] = []  # (seq of the DO_JUMP, item), patched below
    for index, item in enumerate(mission.items):
        first_seq.append(len(enc.items))
        if _encode_command_item(enc, item, jumps):
            continue
        if isinstance(item, Takeoff):
            enc.add(CMD_NAV_TAKEOFF, param4=math.nan, **enc.position(None, None, item.alt_m))
        elif isinstance(item, Waypoint):
            yaw = math.nan if item.yaw_deg is None else item.yaw_deg
            enc.add(CMD_NAV_WAYPOINT, param1=item.hold_s, param2=mission.acceptance_radius_m,
                    param4=yaw, **enc.position(item.north_m, item.east_m, item.alt_m))
        elif isinstance(item, Land):
            enc.add(CMD_NAV_LAND, param4=math.nan, **enc.position(item.north_m, item.east_m, 0.0))
        elif isinstance(item, ReturnToLaunch):
            enc.add(CMD_NAV_RETURN_TO_LAUNCH, FRAME_MISSION)
        elif isinstance(item, Delay):
            enc.add(CMD_NAV_DELAY, FRAME_MISSION, param1=item.seconds, param2=-1.0,
                    param3=-1.0, param4=-1.0)
        elif isinstance(item, ChangeSpeed):
            enc.speed(item.speed_m_s)
            speed = item.speed_m_s
        elif isinstance(item, Lissajous):
            if lissajous != "sample":
                raise MissionCodecError(
                    f"item {index + 1} (lissajous) has no MAVLink mission item; "
                    "call with lissajous='sample' to send it as waypoints along the curve"
                )
            _encode_sampled(enc, item, sample_spacing_m, mission.acceptance_radius_m, speed)
        else:
            raise TypeError(f"not a mission item: {item!r}")
    for seq, jump in jumps:
        if not 0 <= jump.target < len(mission.items):
            raise MissionCodecError(f"jump to item {jump.target + 1}: the mission has "
                                    f"items 1..{len(mission.items)}")
        enc.items[seq] = replace(enc.items[seq], param1=float(first_seq[jump.target]))
    return enc.items


def _encode_command_item(enc: _Encoder, item: MissionItem,
                         jumps: list[tuple[int, Jump]]) -> bool:
    """Encode the loiter, spline, yaw, ROI, jump and payload items; False for others."""
    if isinstance(item, LoiterUnlimited):
        enc.add(CMD_NAV_LOITER_UNLIM, param4=math.nan,
                **enc.position(item.north_m, item.east_m, item.alt_m))
    elif isinstance(item, LoiterTurns):
        radius = item.radius_m if item.clockwise else -item.radius_m
        enc.add(CMD_NAV_LOITER_TURNS, param1=item.turns, param3=radius,
                **enc.position(item.north_m, item.east_m, item.alt_m))
    elif isinstance(item, SplineWaypoint):
        enc.add(CMD_NAV_SPLINE_WAYPOINT, param1=item.hold_s,
                **enc.position(item.north_m, item.east_m, item.alt_m))
    elif isinstance(item, ConditionYaw):
        enc.add(CMD_CONDITION_YAW, FRAME_MISSION, param1=item.angle_deg,
                param2=item.rate_deg_s, param3=float(item.direction),
                param4=1.0 if item.relative else 0.0)
    elif isinstance(item, SetRoi):
        enc.add(CMD_DO_SET_ROI_LOCATION, **enc.position(item.north_m, item.east_m,
                                                        item.alt_m))
    elif isinstance(item, RoiNone):
        enc.add(CMD_DO_SET_ROI_NONE, FRAME_MISSION)
    elif isinstance(item, Jump):
        jumps.append((len(enc.items), item))
        enc.add(CMD_DO_JUMP, FRAME_MISSION, param2=float(item.repeat))
    elif isinstance(item, LandStart):
        enc.add(CMD_DO_LAND_START, FRAME_MISSION)
    elif isinstance(item, Command):
        p = item.params
        enc.add(item.command, FRAME_MISSION, param1=p[0], param2=p[1], param3=p[2],
                param4=p[3], x=_int32(p[4]), y=_int32(p[5]), z=p[6])
    else:
        return False
    return True


def _int32(value: float) -> int:
    """A param5/6 as MISSION_ITEM_INT's integer x/y (non-finite: 0)."""
    if not math.isfinite(value):
        return 0
    return int(min(max(round(value), -(2**31)), INT32_MAX))


def _encode_sampled(enc: _Encoder, item: Lissajous, spacing_m: float, radius_m: float,
                    cruise_m_s: float) -> None:
    points = sample_lissajous(item, spacing_m)
    if len(points) > MAX_SAMPLED_ITEMS:
        raise MissionCodecError(
            f"lissajous sampled every {spacing_m} m gives {len(points)} waypoints "
            f"(limit {MAX_SAMPLED_ITEMS}); use a larger sample_spacing_m"
        )
    # Transit to the first point at cruise speed, then the curve at its mean speed.
    north, east = points[0]
    enc.add(CMD_NAV_WAYPOINT, param2=radius_m, param4=item.yaw_deg,
            **enc.position(north, east, item.alt_m))
    mean_speed = path_length(item) / item.duration_s
    if mean_speed > 0.0:
        enc.speed(mean_speed)
    for north, east in points[1:]:
        enc.add(CMD_NAV_WAYPOINT, param2=radius_m, param4=item.yaw_deg,
                **enc.position(north, east, item.alt_m))
    if mean_speed > 0.0:
        enc.speed(cruise_m_s)


# --------------------------------------------------------------------------- decoding


class _Decoder:
    """Turns one MavItem's position fields into local metres."""

    def __init__(self, home: Home) -> None:
        self.home = home

    def fail(self, item: MavItem, text: str) -> MissionCodecError:
        label = _cmd_label(item.command)
        return MissionCodecError(f"seq {item.seq} ({label}): {text}", seq=item.seq,
                                 label=label, detail=text)

    def altitude(self, item: MavItem) -> float:
        if not math.isfinite(item.z):
            raise self.fail(item, f"altitude z must be a finite number, got {item.z}")
        if item.frame in ABSOLUTE_FRAMES:
            return round(_f32(item.z) - self.home.alt_m, 4)
        if item.frame in RELATIVE_FRAMES:
            return _f32(item.z)
        if item.frame == FRAME_LOCAL_NED:
            return -_f32(item.z)
        raise self._frame_error(item)

    def horizontal(self, item: MavItem, optional: bool) -> tuple[float | None, float | None]:
        """(north_m, east_m); (None, None) for 'current position' when ``optional``."""
        if item.frame in ABSOLUTE_FRAMES + RELATIVE_FRAMES:
            if optional and (INT32_MAX in (item.x, item.y) or (item.x == 0 and item.y == 0)):
                return None, None
            lat, lon = e7_to_deg(item.x), e7_to_deg(item.y)
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                raise self.fail(item, f"latitude/longitude out of range: {lat}, {lon}")
            north, east = global_to_local(lat, lon, self.home)
            return round(north, 4) + 0.0, round(east, 4) + 0.0  # + 0.0: no -0.0
        if item.frame == FRAME_LOCAL_NED:
            if optional and INT32_MAX in (item.x, item.y):
                return None, None
            return item.x / 1e4, item.y / 1e4
        raise self._frame_error(item)

    def _frame_error(self, item: MavItem) -> MissionCodecError:
        if item.frame in (FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT):
            why = "terrain-relative altitude is not supported"
        elif item.frame == FRAME_MISSION:
            why = "this command needs a position, which MAV_FRAME_MISSION does not carry"
        else:
            why = "supported frames: 0/5 global AMSL, 3/6 global relative, 1 local NED"
        return self.fail(item, f"frame {item.frame} ({frame_name(item.frame)}): {why}")


def _cmd_label(command: int) -> str:
    return COMMAND_NAMES.get(command, command_name(command))


def _f32(value: float) -> float:
    """The shortest decimal that is the same float32: params travel as float32 on the wire,
    so 0.2 arrives as 0.20000000298...; this gives 0.2 back."""
    if not math.isfinite(value) or abs(value) > 3.0e38:
        return value
    return float(str(np.float32(value)))


def _param(dec: _Decoder, item: MavItem, name: str, value: float, *,
           minimum: float | None = None, strict: bool = False, unit: str = "") -> float:
    """A finite parameter (optionally >= or > ``minimum``), float32 noise removed."""
    if not math.isfinite(value):
        raise dec.fail(item, f"{name} must be a finite number, got {value}")
    if minimum is not None and not (value > minimum if strict else value >= minimum):
        rule = f"{'>' if strict else '>='} {minimum:g} {unit}".rstrip()
        raise dec.fail(item, f"{name} must be {rule}, got {value}")
    return _f32(value)


def _decode_one(dec: _Decoder, item: MavItem) -> MissionItem | None:
    """One MavItem as a mission item (None for an item with no effect)."""
    cmd = item.command
    if cmd in (CMD_NAV_WAYPOINT, CMD_NAV_LOITER_TIME):
        north, east = dec.horizontal(item, optional=False)
        hold = _param(dec, item, "hold time param1", item.param1, minimum=0.0, unit="s")
        yaw = None
        if cmd == CMD_NAV_WAYPOINT and not math.isnan(item.param4):
            yaw = _param(dec, item, "yaw param4", item.param4)
        alt = dec.altitude(item)
        return Waypoint(north_m=north, east_m=east, alt_m=alt, hold_s=hold, yaw_deg=yaw)
    if cmd == CMD_NAV_TAKEOFF:
        alt = dec.altitude(item)
        if not alt > 0.0:
            raise dec.fail(item, f"takeoff altitude must be > 0 m above home, got {alt}")
        return Takeoff(alt_m=alt)
    if cmd == CMD_NAV_LAND:
        north, east = dec.horizontal(item, optional=True)
        return Land(north_m=north, east_m=east)
    if cmd == CMD_NAV_RETURN_TO_LAUNCH:
        return ReturnToLaunch()
    if cmd == CMD_NAV_DELAY:
        if item.param1 < 0.0:
            raise dec.fail(item, "time-of-day delays (param1 = -1) are not supported")
        return Delay(seconds=_param(dec, item, "delay param1", item.param1, minimum=0.0,
                                    unit="s"))
    if cmd == CMD_DO_CHANGE_SPEED:
        if item.param1 not in (0.0, 1.0):
            raise dec.fail(item, f"speed type param1 = {item.param1:g} is not supported "
                                 "(0 airspeed or 1 ground speed)")
        if item.param2 == -1.0:
            return None  # "no change"
        return ChangeSpeed(speed_m_s=_param(dec, item, "speed param2", item.param2,
                                            minimum=0.0, strict=True, unit="m/s"))
    out = _decode_command(dec, item)
    if out is not None:
        return out
    supported = ", ".join(f"{n} {c}" for c, n in COMMAND_NAMES.items())
    raise dec.fail(item, f"command {cmd} is not supported (supported: {supported}, and "
                         "the payload commands DO_SET_SERVO, camera and gimbal commands)")


def _whole(dec: _Decoder, item: MavItem, name: str, value: float, minimum: int) -> int:
    """A parameter that must be a whole number >= ``minimum``."""
    if not (math.isfinite(value) and float(value).is_integer() and value >= minimum):
        raise dec.fail(item, f"{name} must be a whole number >= {minimum}, got {value}")
    return int(value)


def _decode_command(dec: _Decoder, item: MavItem) -> MissionItem | None:
    """The loiter, spline, yaw, ROI, jump, land-start and payload items (None: other)."""
    cmd = item.command
    if cmd == CMD_NAV_LOITER_UNLIM:
        north, east = dec.horizontal(item, optional=True)
        return LoiterUnlimited(north_m=north, east_m=east, alt_m=dec.altitude(item))
    if cmd == CMD_NAV_LOITER_TURNS:
        north, east = dec.horizontal(item, optional=True)
        turns = _param(dec, item, "turns param1", item.param1, minimum=0.0, strict=True)
        radius = _param(dec, item, "radius param3", item.param3)
        return LoiterTurns(north_m=north, east_m=east, alt_m=dec.altitude(item), turns=turns,
                           radius_m=abs(radius), clockwise=radius >= 0.0)
    if cmd == CMD_NAV_SPLINE_WAYPOINT:
        north, east = dec.horizontal(item, optional=False)
        hold = _param(dec, item, "hold time param1", item.param1, minimum=0.0, unit="s")
        return SplineWaypoint(north_m=north, east_m=east, alt_m=dec.altitude(item),
                              hold_s=hold)
    if cmd == CMD_CONDITION_YAW:
        angle = _param(dec, item, "angle param1", item.param1)
        rate = _param(dec, item, "rate param2", item.param2, minimum=0.0, unit="deg/s")
        if item.param3 not in (-1.0, 0.0, 1.0):
            raise dec.fail(item, f"direction param3 must be -1, 0 or 1, got {item.param3}")
        if item.param4 not in (0.0, 1.0):
            raise dec.fail(item, f"relative param4 must be 0 or 1, got {item.param4}")
        return ConditionYaw(angle_deg=angle, rate_deg_s=rate, direction=int(item.param3),
                            relative=item.param4 == 1.0)
    if cmd in (CMD_DO_SET_ROI_LOCATION, CMD_DO_SET_ROI):
        if cmd == CMD_DO_SET_ROI and item.param1 == MAV_ROI_NONE:
            return RoiNone()
        if item.frame == FRAME_MISSION:
            if cmd == CMD_DO_SET_ROI:
                return RoiNone()
            raise dec._frame_error(item)
        north, east = dec.horizontal(item, optional=True)
        if north is None or east is None:
            return RoiNone()  # a location of 0, 0 cancels the ROI
        alt = dec.altitude(item) if math.isfinite(item.z) else 0.0
        return SetRoi(north_m=north, east_m=east, alt_m=alt)
    if cmd == CMD_DO_SET_ROI_NONE:
        return RoiNone()
    if cmd == CMD_DO_JUMP:
        target = _whole(dec, item, "target seq param1", item.param1, 0)
        repeat = _whole(dec, item, "repeat count param2", item.param2, -1)
        return Jump(target=target, repeat=repeat)  # target: a seq until _resolve_jumps
    if cmd == CMD_DO_LAND_START:
        return LandStart()
    if cmd in PAYLOAD_COMMANDS:
        return Command(command=cmd, params=(
            _f32(item.param1), _f32(item.param2), _f32(item.param3), _f32(item.param4),
            float(item.x), float(item.y), _f32(item.z)))
    return None


def _resolve_jumps(dec: _Decoder, todo: list[MavItem], decoded: list[MissionItem | None],
                   nothing: set[int], first: int) -> list[MissionItem | None]:
    """DO_JUMP targets (seqs) as indices into the decoded mission's items."""
    index_at: list[int] = []  # the mission index of the first flown item at or after k
    flown = 0
    for k in range(len(todo)):
        index_at.append(flown)
        if k not in nothing:
            flown += 1
    out = list(decoded)
    for k, (item, got) in enumerate(zip(todo, decoded, strict=True)):
        if not isinstance(got, Jump):
            continue
        at = max(got.target - first, 0)
        if got.target >= first + len(todo):
            raise dec.fail(item, f"jump target seq {got.target} is not in the mission "
                                 f"(seq {first}..{first + len(todo) - 1})")
        if at == k:
            raise dec.fail(item, "a jump to itself would never end")
        if index_at[at] >= flown:
            raise dec.fail(item, f"jump target seq {got.target} flies nothing")
        out[k] = Jump(target=index_at[at], repeat=got.repeat)
    return out


@dataclass(frozen=True)
class DecodedItems:
    """What a list of MAVLink items decodes to, and how the items map onto it.

    ``first`` is the index of the first item after a skipped home item (0 or 1);
    ``flies_nothing`` the indices, counted from ``first``, of the items that became no
    mission item (a leading DO_CHANGE_SPEED, which sets ``speed_m_s``, and "no change"
    speed items); ``speed_set`` / ``radius_set`` whether the items set the mission's
    cruise speed and acceptance radius (else it has the defaults).
    """

    mission: Mission
    first: int
    flies_nothing: frozenset[int]
    speed_set: bool
    radius_set: bool


def decode_mav_items(
    items: list[MavItem],
    home: Home,
    name: str = "vehicle",
    *,
    seq0_is_home: bool = True,
    acceptance_radius_m: float = 0.2,
) -> DecodedItems:
    """The mission that ``items`` (in seq order) describe, positions relative to ``home``.

    With ``seq0_is_home`` (default) a home item at seq 0 (see :func:`is_home_item`) is
    skipped.  A leading DO_CHANGE_SPEED becomes the mission's ``speed_m_s`` (else 1 m/s);
    the first waypoint's param2, when > 0, its ``acceptance_radius_m`` (else the given
    default).  Raises MissionCodecError naming the seq of the first item it cannot fly.
    """
    dec = _Decoder(home)
    first = 1 if seq0_is_home and items and is_home_item(items[0]) else 0
    todo = list(items[first:])
    for item in todo:
        if item.mission_type != 0:
            raise dec.fail(item, f"mission_type {item.mission_type} is not a mission item")
    decoded = [_decode_one(dec, item) for item in todo]
    nothing = {k for k, out in enumerate(decoded) if out is None}
    speed, speed_set = 1.0, bool(decoded) and isinstance(decoded[0], ChangeSpeed)
    if speed_set:
        speed = decoded[0].speed_m_s
        nothing.add(0)
    decoded = _resolve_jumps(dec, todo, decoded, nothing, first)
    radius, radius_set = acceptance_radius_m, False
    for k, (item, out) in enumerate(zip(todo, decoded, strict=True)):
        if k not in nothing and isinstance(out, Waypoint) and item.command == CMD_NAV_WAYPOINT:
            if math.isfinite(item.param2) and item.param2 > 0.0:
                radius, radius_set = _f32(item.param2), True
            break
    mission = Mission(
        name=name,
        items=tuple(out for k, out in enumerate(decoded) if k not in nothing),
        speed_m_s=speed,
        acceptance_radius_m=radius,
        home=home,
    )
    return DecodedItems(mission, first, frozenset(nothing), speed_set, radius_set)


def mav_items_to_mission(
    items: list[MavItem],
    home: Home,
    name: str = "vehicle",
    *,
    seq0_is_home: bool = True,
    acceptance_radius_m: float = 0.2,
) -> Mission:
    """The mission of :func:`decode_mav_items`, without how the items map onto it."""
    return decode_mav_items(items, home, name, seq0_is_home=seq0_is_home,
                            acceptance_radius_m=acceptance_radius_m).mission
