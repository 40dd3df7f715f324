"""Mission items as the navigator sees them: local frame, paper axes.

Positions are metres relative to home: ``north_m`` (paper x), ``east_m`` (paper y) and
``alt_m`` (paper z, altitude above home, up).  Angles at this level are degrees, as in
mission files; the reference generator converts to radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # fence.py needs Home from here
    from autopilot.mission.fence import Geofence, RallyPoint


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
    """Climb to the RTL altitude if lower, fly home, land."""


@dataclass(frozen=True)
class Delay:
    """Hold the current position for ``seconds``."""

    seconds: float


@dataclass(frozen=True)
class ChangeSpeed:
    """Set the cruise speed for the following legs (m/s)."""

    speed_m_s: float


MissionItem = Takeoff | Waypoint | Lissajous | Land | ReturnToLaunch | Delay | ChangeSpeed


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
