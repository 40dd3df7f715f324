"""What an item's ``fly`` hook may read and do: the ``Pilot`` the navigator hands it.

The navigator (``autopilot.flight.navigator``) flies a mission item by item; for each
item it calls the kind's ``fly(item, pilot)``, which reads where the plan stands and
appends the item's phases: a line, a hold, a descent, a circle... each built by the
flight layer as a reference segment (``autopilot.flight.reference``).  Between items
the pilot keeps the plan's heading, cruise speed, region of interest and the velocity
the last leg ended with.

Positions are NED metres from home (north, east, down); headings radians; speeds m/s.
A phase ends when its segment is over and (``line``, ``step``, ``spline`` not flown
through) the vehicle is within the acceptance radius of its end, then held ``hold_s``.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

from autopilot.mission.lissajous import LissajousCurve

Point = tuple[float, float, float]
"""NED metres from home."""
STILL: Point = (0.0, 0.0, 0.0)

DEFAULT_YAW_RATE_DEG_S = 30.0
"""Turn rate (deg/s) of a condition_yaw with rate 0, and of blending into an ROI."""


def wrap_angle(a: float) -> float:
    """``a`` (rad) wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class FlightSettings(Protocol):
    """The navigator's settings an item reads (``autopilot.flight.navigator.NavSettings``)."""

    climb_speed_m_s: float
    descent_speed_m_s: float
    rtl_alt_m: float
    rtl_loiter_s: float


class Pilot(Protocol):
    """The navigator's side of a ``fly`` hook (see module doc)."""

    speed_m_s: float
    """Cruise speed (m/s) of the following legs."""
    heading_rad: float
    """The plan's heading after this item."""
    end_velocity: Point
    """Velocity (m/s, NED) this item's last phase ends with (the next spline starts so)."""

    @property
    def here(self) -> Point:
        """Where the plan stands: the end of the last phase."""

    @property
    def settings(self) -> FlightSettings:
        """Climb, descent and RTL settings."""

    def begin(self) -> tuple[float, Point]:
        """Start a moving item: (the heading now, the region of interest's bearing while
        one is set, which becomes ``heading_rad``; the velocity the last leg ended with,
        after which ``end_velocity`` is zero)."""

    def point_at(self, north_m: float, east_m: float) -> None:
        """Set a region of interest: the nose points there from now on."""

    def clear_roi(self) -> None:
        """End the region of interest; the heading of the moment stays."""

    def next_moving_item(self) -> Any:
        """The next item after this one that is not ``instant`` (None at the end)."""

    def jump(self, target: int, repeat: int) -> None:
        """Go on at item ``target``, ``repeat`` times (-1: for ever), counted per jump."""

    def line(self, start: Point, end: Point, speed_m_s: float, yaw_start_rad: float,
             yaw_end_rad: float, hold_s: float = 0.0) -> None:
        """A smooth rest-to-rest leg, turning from one heading to the other."""

    def step(self, end: Point, yaw_rad: float, hold_s: float = 0.0) -> None:
        """The paper's raw step setpoint to ``end``."""

    def hold(self, at: Point, yaw_rad: float, duration_s: float) -> None:
        """Hold a point for ``duration_s``."""

    def hold_until_moved_on(self, at: Point, yaw_rad: float) -> None:
        """Hold a point until the mission is moved on (never reached)."""

    def land(self, start: Point, descent_m_s: float, yaw_rad: float) -> None:
        """Descend from ``start`` until touchdown."""

    def circle(self, centre: Point, radius_m: float, start_rad: float, angle_rad: float,
               speed_m_s: float) -> None:
        """An arc of ``angle_rad`` (positive clockwise seen from above) about ``centre``,
        from the bearing ``start_rad``, nose to the centre."""

    def spline(self, start: Point, end: Point, vel_start: Point, vel_end: Point,
               speed_m_s: float, yaw_start_rad: float, yaw_end_rad: float,
               hold_s: float = 0.0) -> None:
        """A cubic Hermite curve with these end velocities; flown through (over when its
        time is, ``end_velocity`` then ``vel_end``) if ``vel_end`` is not zero, else
        reached and held ``hold_s``."""

    def turn(self, at: Point, yaw_start_rad: float, turn_rad: float, rate_rad_s: float
             ) -> None:
        """Turn on the spot by ``turn_rad`` at up to ``rate_rad_s``."""

    def follow(self, curve: LissajousCurve) -> None:
        """Fly a Lissajous curve for its duration."""
