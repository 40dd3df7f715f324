"""The vehicle's mission: the decoded plan it flies and its progress through it.

A ``Plan`` is what the vehicle is given to fly: a ``Mission`` (the navigator's items)
numbered in *plan steps*, one step per stored mission item, so that progress can be
reported for every item the ground station sent, including the placeholders that fly
nothing (a setting folded into the mission, a "no change" command).  How a step is
numbered on a link (MAVLink seq, home at seq 0) is the protocol layer's business.

``MissionRun`` is the execution state: the mission state, the navigator flying the plan
(while AUTO flies it), the item to resume at, the current step and the steps already
reported reached.  It turns the navigator's events into steps reached; the vehicle
decides when to start and pause.  After a DO_JUMP (the navigator's 'jumped' event) the
steps from the target on are reported again as the mission passes them, and the current
step goes back with it.  A DO_SET_SERVO passed sets ``servo_pwm`` (channel -> PWM, µs)
unless the channel drives a motor or the tail servo (``RESERVED_SERVO_CHANNELS``), which
ArduPilot refuses too; the outputs stay set across missions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import IntEnum

from autopilot.flight.navigator import NavEvent, Navigator
from autopilot.mission.items.command import Command
from autopilot.mission.items.land_start import LandStart
from autopilot.mission.model import Mission

CMD_DO_SET_SERVO = 183
RESERVED_SERVO_CHANNELS = frozenset({1, 2, 4, 7})
"""Outputs of the tri frame: motors 1, 2, 4 and the tail servo 7 (SERVO_OUTPUT_RAW)."""
SERVO_CHANNELS = range(1, 17)
SERVO_PWM_RANGE_US = (800, 2200)


class MissionState(IntEnum):
    """MISSION_STATE (MISSION_CURRENT.mission_state)."""

    UNKNOWN = 0
    NO_MISSION = 1
    NOT_STARTED = 2
    ACTIVE = 3
    PAUSED = 4
    COMPLETE = 5


@dataclass(frozen=True)
class Plan:
    """A flyable mission numbered in steps ``0 .. length - 1``.

    ``placeholders`` are the steps that fly nothing; every other step is the next of
    ``mission.items``, in order.  ``default_speed`` / ``default_radius``: the plan sets
    no cruise speed / acceptance radius of its own, so the vehicle's settings apply
    (``mission`` then holds the values of the moment it was decoded).
    """

    mission: Mission
    placeholders: frozenset[int] = frozenset()
    default_speed: bool = False
    default_radius: bool = False

    def __post_init__(self) -> None:
        bad = sorted(s for s in self.placeholders if not 0 <= s < self.length)
        if bad:
            raise ValueError(f"placeholder steps {bad} outside 0..{self.length - 1}")

    @property
    def length(self) -> int:
        """Number of steps (flown items plus placeholders)."""
        return len(self.mission.items) + len(self.placeholders)

    def flown_steps(self) -> tuple[int, ...]:
        """The step of each navigator item, in item order."""
        return tuple(s for s in range(self.length) if s not in self.placeholders)

    def step_of(self, index: int) -> int:
        """The step of navigator item ``index`` (``length`` past the end)."""
        flown = self.flown_steps()
        return flown[index] if 0 <= index < len(flown) else self.length

    def index_of(self, step: int) -> int:
        """Navigator index of the first flown item at or after ``step`` (len past the end)."""
        for i, s in enumerate(self.flown_steps()):
            if s >= step:
                return i
        return len(self.mission.items)

    def land_start_index(self) -> int | None:
        """Navigator index of the first DO_LAND_START (None without one)."""
        for i, item in enumerate(self.mission.items):
            if isinstance(item, LandStart):
                return i
        return None

    def flown_mission(self, cruise_speed_m_s: float, acceptance_radius_m: float) -> Mission:
        """The mission to fly, the vehicle's settings filled in where the plan has none."""
        m = self.mission
        if self.default_speed:
            m = replace(m, speed_m_s=cruise_speed_m_s)
        if self.default_radius:
            m = replace(m, acceptance_radius_m=acceptance_radius_m)
        return m


@dataclass(frozen=True)
class Reached:
    """Progress to report: ``steps`` reached at ``t_s``; ``complete`` if the mission ended."""

    t_s: float
    steps: tuple[int, ...]
    complete: bool = False


class MissionRun:
    """Progress through the loaded plan (see the module docstring).

    ``nav`` is the navigator flying the plan (None unless AUTO flies it); ``index`` the
    item a start or resume flies from; ``current_step`` the step a ground station sees as
    current; ``error`` why there is no plan ('' if none was stored).
    """

    def __init__(self) -> None:
        self.plan: Plan | None = None
        self.nav: Navigator | None = None
        self.error = ""
        self.state = MissionState.NO_MISSION
        self.index = 0
        self.current_step = 0
        self._reported = -1
        self.servo_pwm: dict[int, int] = {}

    @property
    def no_plan_text(self) -> str:
        """Why no mission can be flown."""
        return self.error or "no mission"

    def load(self, plan: Plan | None, error: str = "") -> bool:
        """A new plan (None: none stored, or ``error`` says why it cannot be flown).

        Returns whether the old plan was being flown (its navigator is dropped).
        """
        was_flying = self.nav is not None
        self.nav = None
        self.plan = plan
        self.error = "" if plan is not None else (error or "no mission")
        self.state = MissionState.NO_MISSION if plan is None else MissionState.NOT_STARTED
        self.index = 0
        self.current_step = 0
        return was_flying

    def resume_index(self) -> int:
        """Where (re-)entering AUTO flies from: the current item, or 0 once complete."""
        return 0 if self.state == MissionState.COMPLETE else self.index

    def set_current(self, step: int) -> int:
        """Make ``step`` current (a valid step); returns its navigator index."""
        self.index = self.plan.index_of(step)
        self.current_step = step
        return self.index

    def start(self, index: int, nav: Navigator, events: list[NavEvent]) -> list[Reached]:
        """``nav`` flies the plan from item ``index`` (``events``: those of its start):
        ACTIVE, the steps before ``index`` count as reported."""
        self._reported = -1 if index == 0 else self.plan.step_of(index - 1)
        self.state = MissionState.ACTIVE
        self.nav = nav
        return self.progress(events)

    def pause(self) -> None:
        """AUTO stops flying the plan: an active mission is PAUSED at its current item."""
        if self.nav is not None and self.state == MissionState.ACTIVE:
            self.state = MissionState.PAUSED
            self.index = max(self.nav.index, 0)
        self.nav = None

    def progress(self, events: list[NavEvent]) -> list[Reached]:
        """Follow the navigator's events; returns the steps to report reached."""
        plan = self.plan
        out: list[Reached] = []
        if plan is None:
            return out
        for ev in events:
            if ev.kind == "started":
                self.index = ev.index
                self.current_step = plan.step_of(ev.index)
            elif ev.kind == "reached":
                out.append(Reached(ev.t_s, self._report(plan.step_of(ev.index))))
                if 0 <= ev.index < len(plan.mission.items):
                    self._act(plan.mission.items[ev.index])
            elif ev.kind == "jumped":
                self._reported = plan.step_of(ev.index) - 1
            elif ev.kind == "done":
                out.append(Reached(ev.t_s, self._report(plan.length - 1), complete=True))
                self.state = MissionState.COMPLETE
                self.index = 0
                self.current_step = max(plan.length - 1, 0)
        return out

    def set_servo(self, channel: float, pwm_us: float) -> str:
        """DO_SET_SERVO: output ``channel`` at ``pwm_us``; returns why not ('' if set)."""
        lo, hi = SERVO_PWM_RANGE_US
        if not (math.isfinite(channel) and float(channel).is_integer()
                and int(channel) in SERVO_CHANNELS):
            return f"no servo output {channel:g} (1..16)"
        if int(channel) in RESERVED_SERVO_CHANNELS:
            return f"output {int(channel)} is a motor/tail servo"
        if not (math.isfinite(pwm_us) and lo <= pwm_us <= hi):
            return f"PWM {pwm_us:g} us outside {lo}..{hi}"
        self.servo_pwm[int(channel)] = int(round(pwm_us))
        return ""

    def _act(self, item: object) -> None:
        """What a passed payload command does here: DO_SET_SERVO sets an output."""
        if isinstance(item, Command) and item.command == CMD_DO_SET_SERVO:
            self.set_servo(item.params[0], item.params[1])

    def _report(self, up_to: int) -> tuple[int, ...]:
        """Steps after the last reported one up to ``up_to`` (placeholders passed too)."""
        steps = tuple(range(max(self._reported + 1, 0), min(up_to, self.plan.length - 1) + 1))
        if steps:
            self._reported = steps[-1]
        return steps
