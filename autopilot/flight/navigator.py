"""Mission navigator: which item is active, when it is reached, and its reference.

A state machine fed the vehicle's position and the current time; it returns events and
samples the active reference segment.  The offline ``autopilot fly`` and the real-time
autopilot both drive it the same way.

Each item is planned by its kind (``autopilot.mission.items``: the module of each kind
says how it is flown, ArduCopter's behaviour simplified where noted) through the
navigator's ``ItemPilot``, as phases: a segment and what ends it (its time, arrival
within the acceptance radius and a hold, touchdown, or never).  Items that fly nothing
(a speed, the region of interest, payload commands, markers) are reached at once.
``jump``: back (or on) to the target item, ``repeat`` times or for ever (-1), counted
from the navigator's start; a 'jumped' event names the target.  A loop that flies
nothing ends the mission after ``MAX_INSTANT_ITEMS`` items in a row.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from autopilot.flight.item_pilot import ItemPilot, Phase
from autopilot.flight.reference import HoldSegment, Segment, StepSegment
from autopilot.mission.model import Mission, MissionItem

MAX_INSTANT_ITEMS = 10000
"""Items flying nothing in a row (a jump loop without motion) that end the mission."""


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
class Navigator:
    """Flies ``mission`` item by item.  Call ``start`` once, then ``update`` each tick."""

    mission: Mission
    settings: NavSettings = field(default_factory=NavSettings)
    index: int = -1
    done: bool = False
    landed_at_end: bool = False
    _pilot: ItemPilot = field(init=False)
    _phases: list[Phase] = field(default_factory=list)
    _phase_t0: float = 0.0
    _arrived_t: float | None = None
    _last_end: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _jumps: dict[int, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._pilot = ItemPilot(self.mission, self.settings)

    def start(self, t_s: float, pos_ned: np.ndarray, yaw_rad: float,
              index: int = 0) -> list[NavEvent]:
        """Begin at item ``index`` from the present position and heading."""
        self._pilot.restart(self.mission, self.settings, yaw_rad)
        self._jumps = {}
        self.done = False
        self.index = index - 1
        self._phases = [Phase(StepSegment(tuple(float(v) for v in pos_ned), yaw_rad), "time")]
        self._phase_t0 = t_s
        self._last_end = self._phases[0].segment.end_ned
        return self._next_item(t_s, np.asarray(pos_ned, dtype=float))

    @property
    def speed_m_s(self) -> float:
        """The cruise speed (m/s) of the legs now (the mission's, or a change_speed's)."""
        return self._pilot.speed_m_s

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
        if self._pilot.roi is not None:
            self._pilot.point_rows_at_roi(rows, t)
        return rows

    @property
    def roi(self) -> tuple[float, float] | None:
        """The region of interest (north, east m) the nose points at, or None."""
        return self._pilot.roi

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

    def _phase_complete(self, ph: Phase, t: float, pos: np.ndarray, vel: np.ndarray,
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
        self._pilot.now = t
        instant = 0
        while True:
            instant += 1
            if instant > MAX_INSTANT_ITEMS:  # a jump loop that flies nothing
                self.index = len(self.mission.items) - 1
            self.index += 1
            if self.index >= len(self.mission.items):
                self.done = True
                self._phases = [Phase(HoldSegment(here, self._pilot.heading_rad), "time")]
                self._begin_phase(t)
                events.append(NavEvent("done", self.index, t))
                return events
            item = self.mission.items[self.index]
            events.append(NavEvent("started", self.index, t))
            phases = self._pilot.plan(item, self.index, here)
            if phases:
                self._phases = phases
                self._begin_phase(t)
                return events
            events.append(NavEvent("reached", self.index, t))
            if self._pilot.jump_to is not None:
                self._jump(*self._pilot.jump_to, t, events)

    def _jump(self, target: int, repeat: int, t: float, events: list[NavEvent]) -> None:
        """Go on at ``target`` unless this jump has been taken ``repeat`` times."""
        done = self._jumps.get(self.index, 0)
        if repeat < 0 or done < repeat:
            self._jumps[self.index] = done + 1
            events.append(NavEvent("jumped", target, t))
            self.index = target - 1
