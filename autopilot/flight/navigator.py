"""Mission navigator: which item is active, when it is reached, and its reference.

A state machine fed the vehicle's position and the current time; it returns events and
samples the active reference segment.  The offline ``autopilot fly`` and the real-time
autopilot both drive it the same way.

Beyond waypoints (ArduCopter's behaviour, simplified where noted):

- ``loiter_turns``: fly to the circle's edge nearest the plan's point (straight ahead
  when at the centre), then ``turns`` circles, nose to the centre, at the cruise speed
  but at most ``CIRCLE_RATE_DEG_S`` (ArduCopter's CIRCLE_RATE default); radius 0 is
  ``DEFAULT_CIRCLE_RADIUS_M``.  ``loiter_unlimited``: fly there, hold until the mission
  is moved on (never reached).
- ``spline_waypoint``: a cubic Hermite curve from the plan's point with the tangent of a
  Catmull-Rom spline (previous point to next point) where the next positional item is a
  spline waypoint too: flown through at the cruise speed, without stopping; otherwise it
  ends at rest.
- ``condition_yaw``: turns on the spot (the legs here are rest to rest, so the turn
  happens where ArduCopter would start it), reached when the heading is reached; rate 0
  is ``DEFAULT_YAW_RATE_DEG_S``.  It ends a region of interest, as in ArduCopter.
- ``roi`` / ``roi_none``: while a region of interest is set, every segment's heading is
  replaced by the bearing from its reference point to the ROI (blended in from the
  heading of the moment at ``DEFAULT_YAW_RATE_DEG_S``); within ``ROI_MIN_DIST_M`` the
  heading is held.
- ``jump``: back (or on) to the target item, ``repeat`` times or for ever (-1), counted
  from the navigator's start; a 'jumped' event names the target.  A loop that flies
  nothing ends the mission after ``MAX_INSTANT_ITEMS`` items in a row.
- ``land_start``, payload ``command``: fly nothing (reached at once).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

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
from autopilot.mission.areas import RallySettings, rtl_destination
from autopilot.mission.model import (
    ChangeSpeed,
    Command,
    ConditionYaw,
    Delay,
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

DEFAULT_CIRCLE_RADIUS_M = 10.0
"""Circle radius (m) of a loiter_turns with radius 0 (ArduCopter's CIRCLE_RADIUS)."""
CIRCLE_RATE_DEG_S = 20.0
"""Fastest turn (deg/s) about a loiter_turns centre (ArduCopter's CIRCLE_RATE default)."""
DEFAULT_YAW_RATE_DEG_S = 30.0
"""Turn rate (deg/s) of a condition_yaw with rate 0, and of blending into an ROI."""
ROI_MIN_DIST_M = 0.5
"""Closer than this (m, horizontally) to the ROI the heading is held."""
MAX_INSTANT_ITEMS = 10000
"""Items flying nothing in a row (a jump loop without motion) that end the mission."""
_INSTANT = (ChangeSpeed, SetRoi, RoiNone, Command, LandStart)
_ZERO = (0.0, 0.0, 0.0)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class NavSettings:
    """Navigator settings (SI units)."""

    climb_speed_m_s: float = 1.0
    descent_speed_m_s: float = 0.5
    rtl_alt_m: float = 5.0
    settle_speed_m_s: float = 0.3
    rtl_loiter_s: float = 0.0  # hold above the destination before the descent (RTL_LOIT_TIME)


@dataclass(frozen=True)
class NavEvent:
    """Something the navigator did: ``kind`` is 'started', 'reached', 'jumped' (``index``
    the jump's target item) or 'done'."""

    kind: str
    index: int
    t_s: float


@dataclass
class _Phase:
    """One piece of an item: a segment, and what must hold for it to end."""

    segment: Segment
    until: str  # 'time' (segment over), 'arrive' (over and within radius), 'landed',
    # 'never' (held until the mission is moved on)
    hold_s: float = 0.0


@dataclass
class Navigator:
    """Flies ``mission`` item by item.  Call ``start`` once, then ``update`` each tick."""

    mission: Mission
    settings: NavSettings = field(default_factory=NavSettings)
    index: int = -1
    done: bool = False
    landed_at_end: bool = False
    speed_m_s: float = 0.0
    _phases: list[_Phase] = field(default_factory=list)
    _phase_t0: float = 0.0
    _arrived_t: float | None = None
    _yaw: float = 0.0
    _last_end: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _now: float = 0.0
    _vel_end: tuple[float, float, float] = _ZERO
    _jumps: dict[int, int] = field(default_factory=dict)
    _roi: tuple[float, float] | None = None
    _roi_t0: float = 0.0
    _roi_offset: float = 0.0
    _roi_hold: float = 0.0

    def start(self, t_s: float, pos_ned: np.ndarray, yaw_rad: float,
              index: int = 0) -> list[NavEvent]:
        """Begin at item ``index`` from the present position and heading."""
        self.speed_m_s = self.mission.speed_m_s
        self._yaw = yaw_rad
        self._vel_end, self._jumps, self._roi = _ZERO, {}, None
        self.done = False
        self.index = index - 1
        self._phases = [_Phase(StepSegment(tuple(float(v) for v in pos_ned), yaw_rad), "time")]
        self._phase_t0 = t_s
        self._last_end = self._phases[0].segment.end_ned
        return self._next_item(t_s, np.asarray(pos_ned, dtype=float))

    @property
    def segment(self) -> Segment:
        """The active reference segment."""
        return self._phases[0].segment

    @property
    def item(self) -> MissionItem | None:
        """The active item, or None when done."""
        if self.done or not 0 <= self.index < len(self.mission.items):
            return None
        return self.mission.items[self.index]

    def reference(self, t_s: np.ndarray) -> np.ndarray:
        """Reference rows (len(t_s), 13) of the active segment at absolute times ``t_s``
        (the heading pointing at the region of interest while one is set)."""
        t = np.asarray(t_s, dtype=float)
        rows = self.segment.sample(t - self._phase_t0)
        if self._roi is not None:
            self._point_at_roi(rows, t)
        return rows

    @property
    def roi(self) -> tuple[float, float] | None:
        """The region of interest (north, east m) the nose points at, or None."""
        return self._roi

    def _point_at_roi(self, rows: np.ndarray, t: np.ndarray) -> None:
        """Replace the heading of ``rows`` by the bearing to the ROI (in place)."""
        dx = self._roi[0] - rows[:, 0]
        dy = self._roi[1] - rows[:, 1]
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

    def _yaw_now(self, here: tuple[float, float, float]) -> float:
        """The reference heading at the plan's point now (ROI included)."""
        if self._roi is None:
            return self._yaw
        row = HoldSegment(here, self._yaw).sample(np.zeros(1))
        self._point_at_roi(row, np.array([self._now]))
        return float(row[0, R_YAW])

    @property
    def landing(self) -> bool:
        """True while the active phase ends on touchdown (a landing descent)."""
        return bool(self._phases) and self._phases[0].until == "landed"

    def segment_end_s(self) -> float:
        """Absolute time at which the active segment's motion ends (inf for open ones)."""
        return self._phase_t0 + self.segment.duration_s

    def update(self, t_s: float, pos_ned: np.ndarray, vel_ned: np.ndarray,
               landed: bool) -> list[NavEvent]:
        """Advance phases and items that are complete at time ``t_s``."""
        events: list[NavEvent] = []
        pos = np.asarray(pos_ned, dtype=float)
        for _ in range(64):
            if self.done:
                return events
            ph = self._phases[0]
            if not self._phase_complete(ph, t_s, pos, np.asarray(vel_ned), landed):
                return events
            self._last_end = ph.segment.end_ned
            self._phases.pop(0)
            if ph.until == "landed":
                self.landed_at_end = True
            if self._phases:
                self._begin_phase(t_s)
                continue
            events.append(NavEvent("reached", self.index, t_s))
            events += self._next_item(t_s, pos)
        return events

    # -- internals --------------------------------------------------------------------

    def _phase_complete(self, ph: _Phase, t: float, pos: np.ndarray, vel: np.ndarray,
                        landed: bool) -> bool:
        if ph.until == "landed":
            return landed
        if ph.until == "never":
            return False
        if t < self._phase_t0 + ph.segment.duration_s:
            return False
        if ph.until == "arrive":
            end = np.asarray(ph.segment.end_ned)
            near = float(np.linalg.norm(pos - end)) <= self.mission.acceptance_radius_m
            if self._arrived_t is None:
                if not near:
                    return False
                self._arrived_t = t
            return t >= self._arrived_t + ph.hold_s
        return True

    def _begin_phase(self, t: float) -> None:
        self._phase_t0 = t
        self._arrived_t = None

    def _next_item(self, t: float, pos: np.ndarray) -> list[NavEvent]:
        events: list[NavEvent] = []
        # Where the plan stands: the end of the last phase (the reference, not the
        # vehicle, so that legs join without a jump).
        # After a landing the plan stands on the ground where the vehicle is.
        here = tuple(self._last_end)
        if here[2] > 0.0:
            here = (float(pos[0]), float(pos[1]), 0.0)
        self._now = t
        instant = 0
        while True:
            instant += 1
            if instant > MAX_INSTANT_ITEMS:  # a jump loop that flies nothing
                self.index = len(self.mission.items) - 1
            self.index += 1
            if self.index >= len(self.mission.items):
                self.done = True
                self._phases = [_Phase(HoldSegment(here, self._yaw), "time")]
                self._begin_phase(t)
                events.append(NavEvent("done", self.index, t))
                return events
            item = self.mission.items[self.index]
            events.append(NavEvent("started", self.index, t))
            if isinstance(item, Jump):
                events.append(NavEvent("reached", self.index, t))
                done = self._jumps.get(self.index, 0)
                if item.repeat < 0 or done < item.repeat:
                    self._jumps[self.index] = done + 1
                    events.append(NavEvent("jumped", item.target, t))
                    self.index = item.target - 1
                continue
            phases = self._plan(item, here)
            if phases:
                self._phases = phases
                self._begin_phase(t)
                return events
            events.append(NavEvent("reached", self.index, t))

    def _plan(self, item: MissionItem, here: tuple[float, float, float]) -> list[_Phase]:
        """Phases of one item, starting from the reference point ``here`` (NED)."""
        s = self.settings
        if isinstance(item, _INSTANT):
            self._plan_instant(item, here)
            return []
        v0, self._vel_end = self._vel_end, _ZERO
        yaw = self._yaw = self._yaw_now(here)
        if isinstance(item, ConditionYaw):
            self._roi = None
            return self._plan_yaw(item, here, yaw)
        if isinstance(item, LoiterTurns):
            return self._plan_circle(item, here, yaw)
        if isinstance(item, LoiterUnlimited):
            n, e = (here[0], here[1]) if item.north_m is None else (item.north_m, item.east_m)
            end = (n, e, -item.alt_m)
            return [_Phase(LineSegment(here, end, self.speed_m_s, yaw, yaw), "arrive"),
                    _Phase(HoldSegment(end, yaw), "never")]
        if isinstance(item, SplineWaypoint):
            return self._plan_spline(item, here, yaw, v0)
        if isinstance(item, Takeoff):
            end = (here[0], here[1], -item.alt_m)
            return [_Phase(LineSegment(here, end, s.climb_speed_m_s, yaw, yaw), "arrive")]
        if isinstance(item, Waypoint):
            end = (item.north_m, item.east_m, -item.alt_m)
            new_yaw = yaw if item.yaw_deg is None else math.radians(item.yaw_deg)
            self._yaw = new_yaw
            if item.step:
                seg: Segment = StepSegment(end, new_yaw)
            else:
                seg = LineSegment(here, end, self.speed_m_s, yaw, new_yaw)
            return [_Phase(seg, "arrive", item.hold_s)]
        if isinstance(item, Lissajous):
            liss = LissajousSegment.from_item(item)
            new_yaw = liss.yaw_rad
            self._yaw = new_yaw
            transit = LineSegment(here, liss.start_ned, self.speed_m_s, yaw, new_yaw)
            return [_Phase(transit, "arrive"), _Phase(liss, "time")]
        if isinstance(item, Delay):
            return [_Phase(HoldSegment(here, yaw, item.seconds), "time")]
        if isinstance(item, Land):
            start = here
            phases = []
            if item.north_m is not None and item.east_m is not None:
                start = (item.north_m, item.east_m, here[2])
                phases.append(_Phase(LineSegment(here, start, self.speed_m_s, yaw, yaw),
                                     "arrive"))
            phases.append(_Phase(LandSegment(start, s.descent_speed_m_s, yaw), "landed"))
            return phases
        if isinstance(item, ReturnToLaunch):
            self._roi = None  # ArduCopter's RTL flies with its own heading
            return rtl_phases(here, yaw, self.speed_m_s, s, item)
        raise TypeError(f"unknown mission item {item!r}")

    def _plan_instant(self, item: MissionItem, here: tuple[float, float, float]) -> None:
        """Items that fly nothing: a speed, the ROI, payload commands, markers."""
        if isinstance(item, ChangeSpeed):
            self.speed_m_s = item.speed_m_s
        elif isinstance(item, SetRoi):
            yaw = self._yaw_now(here)
            self._roi = (item.north_m, item.east_m)
            self._roi_t0, self._roi_hold, self._roi_offset = self._now, yaw, 0.0
            dx, dy = item.north_m - here[0], item.east_m - here[1]
            if math.hypot(dx, dy) >= ROI_MIN_DIST_M:
                self._roi_offset = _wrap(yaw - math.atan2(dy, dx))
        elif isinstance(item, RoiNone):
            self._yaw = self._yaw_now(here)
            self._roi = None

    def _plan_yaw(self, item: ConditionYaw, here: tuple[float, float, float],
                  yaw: float) -> list[_Phase]:
        """CONDITION_YAW: the turn, as ArduCopter's AutoYaw::set_fixed_yaw works it out."""
        angle = math.radians(item.angle_deg)
        if item.relative:
            turn = (item.direction or 1) * angle
        else:
            turn = _wrap(angle - yaw)
            if item.direction > 0 and turn < 0.0:
                turn += 2.0 * math.pi
            elif item.direction < 0 and turn > 0.0:
                turn -= 2.0 * math.pi
        rate = math.radians(item.rate_deg_s if item.rate_deg_s > 0.0 else DEFAULT_YAW_RATE_DEG_S)
        self._yaw = yaw + turn
        if abs(turn) < 1e-9:
            return []
        return [_Phase(YawSegment(here, yaw, turn, rate), "time")]

    def _plan_circle(self, item: LoiterTurns, here: tuple[float, float, float],
                     yaw: float) -> list[_Phase]:
        """LOITER_TURNS: to the nearest point of the circle, then the turns."""
        cn, ce = (here[0], here[1]) if item.north_m is None else (item.north_m, item.east_m)
        r = item.radius_m if item.radius_m > 0.0 else DEFAULT_CIRCLE_RADIUS_M
        dn, de = here[0] - cn, here[1] - ce
        start = math.atan2(de, dn) if math.hypot(dn, de) > 0.1 else yaw
        centre = (cn, ce, -item.alt_m)
        edge = (cn + r * math.cos(start), ce + r * math.sin(start), -item.alt_m)
        speed = min(self.speed_m_s, math.radians(CIRCLE_RATE_DEG_S) * r)
        angle = 2.0 * math.pi * item.turns * (1.0 if item.clockwise else -1.0)
        circle = CircleSegment(centre, r, start, angle, speed)
        face = yaw + _wrap(start + math.pi - yaw)
        self._yaw = face + angle
        return [_Phase(LineSegment(here, edge, self.speed_m_s, yaw, face), "arrive"),
                _Phase(circle, "time")]

    def _plan_spline(self, item: SplineWaypoint, here: tuple[float, float, float], yaw: float,
                     vel_start: tuple[float, float, float]) -> list[_Phase]:
        """SPLINE_WAYPOINT: a Hermite curve, flown through when a spline point follows."""
        end = (item.north_m, item.east_m, -item.alt_m)
        after = self._next_spline_point() if item.hold_s == 0.0 else None
        vel_end = _ZERO
        if after is not None:
            d = np.subtract(after, here)
            norm = float(np.linalg.norm(d))
            if norm > 1e-6:
                vel_end = tuple(float(v) for v in d / norm * self.speed_m_s)
        seg = SplineSegment.through(here, end, vel_start, vel_end, self.speed_m_s, yaw, yaw)
        if vel_end != _ZERO:
            self._vel_end = vel_end
            return [_Phase(seg, "time")]
        return [_Phase(seg, "arrive", item.hold_s)]

    def _next_spline_point(self) -> tuple[float, float, float] | None:
        """The next spline waypoint's point, if the next item that moves is one."""
        for item in self.mission.items[self.index + 1:]:
            if isinstance(item, SplineWaypoint):
                return (item.north_m, item.east_m, -item.alt_m)
            if not isinstance(item, _INSTANT):
                return None
        return None


def rtl_phases(here: tuple[float, float, float], yaw: float, speed_m_s: float,
               s: NavSettings, item: ReturnToLaunch | None = None) -> list[_Phase]:
    """Climb to the return altitude if lower, fly to home or the rally point ``item``
    chooses (see ``ReturnToLaunch``) at that altitude, hold there ``s.rtl_loiter_s``, land."""
    item = item or ReturnToLaunch()
    dest = rtl_destination(here[0], here[1], item.rally,
                           RallySettings(item.rally_limit_km, item.rally_incl_home))
    now_alt = -here[2]
    alt = max(now_alt, s.rtl_alt_m, 0.0 if dest is None else dest.alt_m)
    if item.max_alt_m is not None and alt > item.max_alt_m:
        alt = max(now_alt, item.max_alt_m)
    phases = []
    top = (here[0], here[1], -alt)
    if abs(top[2] - here[2]) > 1e-6:
        phases.append(_Phase(LineSegment(here, top, s.climb_speed_m_s, yaw, yaw), "arrive"))
    end = (0.0, 0.0, -alt) if dest is None else (dest.north_m, dest.east_m, -alt)
    phases.append(_Phase(LineSegment(top, end, speed_m_s, yaw, yaw), "arrive"))
    if s.rtl_loiter_s > 0.0:
        phases.append(_Phase(HoldSegment(end, yaw, s.rtl_loiter_s), "time"))
    phases.append(_Phase(LandSegment(end, s.descent_speed_m_s, yaw), "landed"))
    return phases
