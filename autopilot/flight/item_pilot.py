"""The navigator's side of the item kinds' ``fly`` hooks: the ``Pilot``
(``autopilot.mission.items.pilot``) that turns an item's phases into reference segments.

Between items it keeps the plan's heading, cruise speed, the velocity the last leg ended
with and the region of interest; ``plan`` asks an item's kind for its phases.  While a
region of interest is set, every segment's heading is replaced by the bearing from its
reference point to the ROI (with its analytic rate, blended in from the heading of the
moment at ``DEFAULT_YAW_RATE_DEG_S``); within ``ROI_MIN_DIST_M`` the heading is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.control.layout import R_YAW, R_YAW_RATE
from autopilot.flight.reference import (
    CircleSegment,
    HoldSegment,
    LandSegment,
    LineSegment,
    LissajousSegment,
    Segment,
    SplineSegment,
    StepSegment,
    YawSegment,
)
from autopilot.mission.items.pilot import (
    DEFAULT_YAW_RATE_DEG_S,
    STILL,
    FlightSettings,
    Point,
    wrap_angle,
)
from autopilot.mission.items.registry import kind_of
from autopilot.mission.lissajous import LissajousCurve
from autopilot.mission.model import Mission, MissionItem

ROI_MIN_DIST_M = 0.5
"""Closer than this (m, horizontally) to the ROI the heading is held."""


@dataclass
class Phase:
    """One piece of an item: a segment, and what must hold for it to end."""

    segment: Segment
    until: str  # 'time' (segment over), 'arrive' (over and within radius), 'landed',
    # 'never' (held until the mission is moved on)
    hold_s: float = 0.0


class ItemPilot:
    """Plans one item at a time for the navigator (implements ``items.pilot.Pilot``)."""

    def __init__(self, mission: Mission, settings: FlightSettings) -> None:
        self.mission = mission
        self._settings = settings
        self.speed_m_s = mission.speed_m_s
        self.heading_rad = 0.0
        self.end_velocity: Point = STILL
        self.roi: tuple[float, float] | None = None
        self.now = 0.0
        self._roi_t0 = 0.0
        self._roi_offset = 0.0
        self._roi_hold = 0.0
        self._here: Point = STILL
        self._index = -1
        self._phases: list[Phase] = []
        self.jump_to: tuple[int, int] | None = None

    def restart(self, mission: Mission, settings: FlightSettings, yaw_rad: float) -> None:
        """A fresh start of ``mission``: its cruise speed, this heading, at rest, no ROI."""
        self.mission, self._settings = mission, settings
        self.speed_m_s = mission.speed_m_s
        self.heading_rad = yaw_rad
        self.end_velocity, self.roi = STILL, None

    def plan(self, item: MissionItem, index: int, here: Point) -> list[Phase]:
        """The phases of item ``index`` from the reference point ``here`` (none: it flies
        nothing; ``jump_to`` then says whether it asked to go on elsewhere)."""
        self._here, self._index = here, index
        self._phases, self.jump_to = [], None
        kind_of(item).fly(item, self)
        return self._phases

    # -- what a fly hook reads --------------------------------------------------------

    @property
    def here(self) -> Point:
        return self._here

    @property
    def settings(self) -> FlightSettings:
        return self._settings

    def begin(self) -> tuple[float, Point]:
        v0, self.end_velocity = self.end_velocity, STILL
        self.heading_rad = self.heading_now()
        return self.heading_rad, v0

    def next_moving_item(self) -> Any:
        for item in self.mission.items[self._index + 1:]:
            if not kind_of(item).instant:
                return item
        return None

    # -- what a fly hook changes ------------------------------------------------------

    def point_at(self, north_m: float, east_m: float) -> None:
        here = self._here
        yaw = self.heading_now()
        self.roi = (north_m, east_m)
        self._roi_t0, self._roi_hold, self._roi_offset = self.now, yaw, 0.0
        dx, dy = north_m - here[0], east_m - here[1]
        if math.hypot(dx, dy) >= ROI_MIN_DIST_M:
            self._roi_offset = wrap_angle(yaw - math.atan2(dy, dx))

    def clear_roi(self) -> None:
        self.heading_rad = self.heading_now()
        self.roi = None

    def jump(self, target: int, repeat: int) -> None:
        self.jump_to = (target, repeat)

    def line(self, start: Point, end: Point, speed_m_s: float, yaw_start_rad: float,
             yaw_end_rad: float, hold_s: float = 0.0) -> None:
        seg = LineSegment(start, end, speed_m_s, yaw_start_rad, yaw_end_rad)
        self._phases.append(Phase(seg, "arrive", hold_s))

    def step(self, end: Point, yaw_rad: float, hold_s: float = 0.0) -> None:
        self._phases.append(Phase(StepSegment(end, yaw_rad), "arrive", hold_s))

    def hold(self, at: Point, yaw_rad: float, duration_s: float) -> None:
        self._phases.append(Phase(HoldSegment(at, yaw_rad, duration_s), "time"))

    def hold_until_moved_on(self, at: Point, yaw_rad: float) -> None:
        self._phases.append(Phase(HoldSegment(at, yaw_rad), "never"))

    def land(self, start: Point, descent_m_s: float, yaw_rad: float) -> None:
        self._phases.append(Phase(LandSegment(start, descent_m_s, yaw_rad), "landed"))

    def circle(self, centre: Point, radius_m: float, start_rad: float, angle_rad: float,
               speed_m_s: float) -> None:
        seg = CircleSegment(centre, radius_m, start_rad, angle_rad, speed_m_s)
        self._phases.append(Phase(seg, "time"))

    def spline(self, start: Point, end: Point, vel_start: Point, vel_end: Point,
               speed_m_s: float, yaw_start_rad: float, yaw_end_rad: float,
               hold_s: float = 0.0) -> None:
        seg = SplineSegment.through(start, end, vel_start, vel_end, speed_m_s, yaw_start_rad,
                                    yaw_end_rad)
        if vel_end != STILL:
            self.end_velocity = vel_end
            self._phases.append(Phase(seg, "time"))
        else:
            self._phases.append(Phase(seg, "arrive", hold_s))

    def turn(self, at: Point, yaw_start_rad: float, turn_rad: float, rate_rad_s: float
             ) -> None:
        self._phases.append(Phase(YawSegment(at, yaw_start_rad, turn_rad, rate_rad_s), "time"))

    def follow(self, curve: LissajousCurve) -> None:
        self._phases.append(Phase(LissajousSegment(curve), "time"))

    # -- the region of interest -------------------------------------------------------

    def point_rows_at_roi(self, rows: np.ndarray, t: np.ndarray) -> None:
        """Replace the heading of reference ``rows`` (at absolute times ``t``) by the
        bearing to the ROI (in place); the ROI must be set."""
        dx = self.roi[0] - rows[:, 0]
        dy = self.roi[1] - rows[:, 1]
        r2 = dx * dx + dy * dy
        near = r2 < ROI_MIN_DIST_M**2
        bearing = np.where(near, self._roi_hold, np.arctan2(dy, dx))
        rate = np.where(near, 0.0, (dy * rows[:, 3] - dx * rows[:, 4]) / np.maximum(r2, 1e-12))
        e0 = self._roi_offset
        span = abs(e0) / math.radians(DEFAULT_YAW_RATE_DEG_S)
        if span > 0.0:
            tau = np.clip((t - self._roi_t0) / span, 0.0, 1.0)
            bearing = bearing + 0.5 * e0 * (1.0 + np.cos(np.pi * tau))
            inside = (tau > 0.0) & (tau < 1.0)
            rate = rate + np.where(inside, -0.5 * e0 * np.pi / span * np.sin(np.pi * tau), 0.0)
        rows[:, R_YAW] = bearing
        rows[:, R_YAW_RATE] = rate

    def heading_now(self) -> float:
        """The reference heading at the plan's point now (ROI included)."""
        if self.roi is None:
            return self.heading_rad
        row = HoldSegment(self._here, self.heading_rad).sample(np.zeros(1))
        self.point_rows_at_roi(row, np.array([self.now]))
        return float(row[0, R_YAW])
