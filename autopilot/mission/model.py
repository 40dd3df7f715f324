"""The mission as the navigator sees it: its home, settings and items, local frame.

Positions are metres relative to home: ``north_m`` (paper x), ``east_m`` (paper y) and
``alt_m`` (paper z, altitude above home, up).  Angles at this level are degrees, as in
mission files; the reference generator converts to radians.  The item kinds (takeoff,
waypoint, ...) are each declared in their own module of ``autopilot.mission.items``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from autopilot.mission.areas import Geofence, RallyPoint


@dataclass(frozen=True)
class Home:
    """Geodetic origin of the local frame (degrees, metres AMSL)."""

    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0


class MissionItem:
    """Base class of every mission item's dataclass (``autopilot.mission.items``)."""

    __slots__ = ()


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
