"""The mission-codec cases: the shipped missions' directory, a home, ``ALL_ITEMS`` (a
mission with every item kind the codec carries), pymap3d's WGS84 for reference
positions, and comparisons of MavItem lists (NaN equal to NaN) and of missions
(positions within a tolerance)."""

from __future__ import annotations

import math
from dataclasses import astuple, fields
from pathlib import Path

import pymap3d

from autopilot.mission.items.change_speed import ChangeSpeed
from autopilot.mission.items.delay import Delay
from autopilot.mission.items.land import Land
from autopilot.mission.items.rtl import ReturnToLaunch
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
HOME = Home(lat_deg=47.397742, lon_deg=8.545594, alt_m=488.0)

ALL_ITEMS = Mission(
    name="all",
    speed_m_s=2.0,
    acceptance_radius_m=0.5,
    items=(
        ChangeSpeed(1.5),
        Takeoff(5.0),
        Waypoint(5.0, 0.0, 5.0),
        Waypoint(5.0, 5.0, 6.5, hold_s=2.0, yaw_deg=90.0),
        Delay(3.0),
        Waypoint(-120.25, 310.5, 10.0, yaw_deg=-45.0),
        Land(2.0, -3.0),
        Takeoff(4.0),
        ReturnToLaunch(),
        Land(),
    ),
)


WGS84 = pymap3d.Ellipsoid.from_name("wgs84")


def latlon_from_home(north_m: float, east_m: float, home: Home) -> tuple[float, float]:
    """pymap3d's lat/lon (deg) of the tangent-plane point (north, east) from home."""
    lat, lon, _h = pymap3d.ned2geodetic(north_m, east_m, 0.0, home.lat_deg, home.lon_deg,
                                        home.alt_m, WGS84)
    return lat, lon


def same_items(a: list[MavItem], b: list[MavItem]) -> bool:
    """MavItem lists equal, NaN equal to NaN."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        for u, v in zip(astuple(x), astuple(y), strict=True):
            if not (u == v or (isinstance(u, float) and math.isnan(u) and math.isnan(v))):
                return False
    return True


def close_missions(a: Mission, b: Mission, tol_m: float) -> bool:
    """Same item kinds and values, positions within ``tol_m``."""
    if len(a.items) != len(b.items):
        return False
    for x, y in zip(a.items, b.items, strict=True):
        if type(x) is not type(y):
            return False
        for f in fields(x):
            u, v = getattr(x, f.name), getattr(y, f.name)
            if isinstance(u, float) and isinstance(v, float):
                if abs(u - v) > tol_m:
                    return False
            elif u != v:
                return False
    return (a.speed_m_s, a.acceptance_radius_m) == (b.speed_m_s, b.acceptance_radius_m)
