"""Mission items as the navigator sees them: local frame, paper axes.

Positions are metres relative to home: ``north_m`` (paper x), ``east_m`` (paper y) and
``alt_m`` (paper z, altitude above home, up).  Angles at this level are degrees, as in
mission files; the reference generator converts to radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # areas.py and fence.py import this module
    from autopilot.mission.areas import Geofence, RallyPoint


@dataclass(frozen=True)
class Home:
    """Geodetic origin of the local frame (degrees, metres AMSL)."""

    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0


@dataclass(frozen=True)
class Takeoff:
    """Vertical climb from the current position to ``alt_m`` above home."""

    alt_m: float


@dataclass(frozen=True)
class Waypoint:
    """Fly a smooth leg to a point; hold there ``hold_s`` seconds.

    ``yaw_deg`` None keeps the current heading.  ``step`` True uses the paper's raw
    step setpoint instead of the smooth cruise-speed profile.
    """

    north_m: float
    east_m: float
    alt_m: float
    hold_s: float = 0.0
    yaw_deg: float | None = None
    step: bool = False


@dataclass(frozen=True)
class Lissajous:
    """x = x0 + ax*cos(wx*t + px), y = y0 + ay*sin(wy*t + py), altitude alt_m.

    Flown for ``duration_s`` after a transit to its first point.
    """

    ax_m: float
    ay_m: float
    wx_rad_s: float
    wy_rad_s: float
    alt_m: float
    duration_s: float
    x0_m: float = 0.0
    y0_m: float = 0.0
    px_rad: float = 0.0
    py_rad: float = 0.0
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class Land:
    """Descend gently at the current (or given) horizontal position, disarm on touchdown."""

    north_m: float | None = None
    east_m: float | None = None


@dataclass(frozen=True)
class ReturnToLaunch:
    """Climb to the RTL altitude if lower, fly home or to a rally point, land.

    Without ``rally`` points it returns home.  With them the destination is chosen when
    the item starts, by AP_Rally's rule (``areas.rtl_destination``) with
    ``rally_limit_km`` (RALLY_LIMIT_KM, km) and ``rally_incl_home`` (RALLY_INCL_HOME).
    The return altitude (m above home) is the highest of RTL_ALT, the present altitude
    and the rally point's; ``max_alt_m`` (the fence ceiling less its margin) caps it, but
    never below the present altitude (ArduCopter's RTL).
    """

    rally: tuple[RallyPoint, ...] = ()
    rally_limit_km: float = 0.3
    rally_incl_home: bool = True
    max_alt_m: float | None = None


@dataclass(frozen=True)
class Delay:
    """Hold the current position for ``seconds``."""

    seconds: float


@dataclass(frozen=True)
class ChangeSpeed:
    """Set the cruise speed for the following legs (m/s)."""

    speed_m_s: float


@dataclass(frozen=True)
class LoiterUnlimited:
    """Fly to a point (None north/east: where the plan stands) and hold there until the
    mission is moved on (a new current item, a mode change): NAV_LOITER_UNLIM."""

    north_m: float | None
    east_m: float | None
    alt_m: float


@dataclass(frozen=True)
class LoiterTurns:
    """Circle ``turns`` times about a centre (None: where the plan stands): NAV_LOITER_TURNS.

    ``radius_m`` 0 means ArduCopter's default circle radius (CIRCLE_RADIUS, 10 m);
    ``clockwise`` seen from above (MAVLink: a negative radius is counter-clockwise).
    """

    north_m: float | None
    east_m: float | None
    alt_m: float
    turns: float
    radius_m: float = 0.0
    clockwise: bool = True


@dataclass(frozen=True)
class SplineWaypoint:
    """A waypoint reached along a smooth curve (NAV_SPLINE_WAYPOINT), held ``hold_s``."""

    north_m: float
    east_m: float
    alt_m: float
    hold_s: float = 0.0


@dataclass(frozen=True)
class ConditionYaw:
    """Turn to a heading (CONDITION_YAW): ``angle_deg`` absolute (0 north) or, with
    ``relative``, an offset; ``rate_deg_s`` 0 = default rate; ``direction`` -1 counter-
    clockwise, 0 shortest (absolute only), 1 clockwise."""

    angle_deg: float
    rate_deg_s: float = 0.0
    direction: int = 0
    relative: bool = False


@dataclass(frozen=True)
class SetRoi:
    """Point the nose at a location while it is set (DO_SET_ROI_LOCATION)."""

    north_m: float
    east_m: float
    alt_m: float = 0.0


@dataclass(frozen=True)
class RoiNone:
    """Stop pointing at the region of interest (DO_SET_ROI_NONE)."""


@dataclass(frozen=True)
class Jump:
    """Go on at item ``target`` (index into ``Mission.items``, from 0) ``repeat`` times
    (-1: for ever), then continue after the jump (DO_JUMP)."""

    target: int
    repeat: int


@dataclass(frozen=True)
class LandStart:
    """Start of the landing sequence that RTL flies when the mission has one
    (DO_LAND_START); flies nothing itself."""


@dataclass(frozen=True)
class Command:
    """A payload command stored and passed (camera, gimbal, servo, relay): MAV_CMD
    ``command`` with its seven parameters as MAVLink numbers them (param5-7 = x, y, z).
    Only DO_SET_SERVO acts here (on the servo outputs); the others fly nothing."""

    command: int
    params: tuple[float, float, float, float, float, float, float] = (0.0,) * 7


MissionItem = (Takeoff | Waypoint | Lissajous | Land | ReturnToLaunch | Delay | ChangeSpeed
               | LoiterUnlimited | LoiterTurns | SplineWaypoint | ConditionYaw | SetRoi
               | RoiNone | Jump | LandStart | Command)


@dataclass(frozen=True)
class Mission:
    """A whole mission: settings plus its ordered items, and the fence and rally points
    that travel with it (uploaded as mission_type 1 and 2)."""

    name: str
    items: tuple[MissionItem, ...]
    description: str = ""
    speed_m_s: float = 1.0
    acceptance_radius_m: float = 0.2
    home: Home | None = None
    fence: Geofence | None = None
    rally: tuple[RallyPoint, ...] = ()
    source: str = field(default="", compare=False)
