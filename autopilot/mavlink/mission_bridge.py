"""Between the stored MAVLink mission and the vehicle: plans in, seq numbers out (I/O-free).

The vehicle flies decoded plans and counts its progress in plan steps
(``autopilot.vehicle.mission.Plan``).  This module is the one place that knows how
those relate to MAVLink mission items:

- ``decode_plan`` turns the uploaded items into a ``Plan`` with ``autopilot.mission.
  codec``: seq 0 is dropped when it is the home item (QGroundControl, MAVProxy), every
  other item is one plan step; a leading DO_CHANGE_SPEED (it becomes the cruise speed)
  and DO_CHANGE_SPEED "no change" items are placeholder steps, flown as nothing but
  reported reached when the mission passes them.  A plan without a leading speed or a
  waypoint acceptance radius takes the vehicle's settings (WPNAV_SPEED, WPNAV_RADIUS).
- DO_JUMP targets are decoded to plan items (``codec``); the vehicle's navigator follows
  jumps as it flies, so MISSION_CURRENT goes back to the target's seq and the items from
  there are reported reached again (a repeat of -1 loops until the mission is moved on).
  Payload commands (camera, gimbal, servo, relay) are plan steps that fly nothing.
- ``SeqMap`` numbers the steps: step ``i`` is seq ``i + first_seq`` (``first_seq`` 1
  with a home item, else 0, as MAVSDK sends its first waypoint at seq 0).
- ``MissionBridge`` loads a committed upload into the vehicle and answers in seqs:
  MISSION_CURRENT's seq and total, MISSION_ITEM_REACHED, MISSION_SET_CURRENT,
  DO_SET_MISSION_CURRENT and MISSION_START's first item.  The mission server keeps the
  uploaded items themselves, so a download returns them exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from autopilot.mission.codec import decode_mav_items
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home
from autopilot.vehicle.events import Outcome
from autopilot.vehicle.mission import Plan
from autopilot.vehicle.vehicle import Vehicle

UINT16_MAX = 65535


@dataclass(frozen=True)
class SeqMap:
    """MAVLink numbering of a plan's steps: ``count`` items stored, step 0 at ``first_seq``."""

    first_seq: int
    count: int

    @property
    def total(self) -> int:
        """MISSION_CURRENT.total: items excluding home."""
        return self.count - self.first_seq

    def seq_of(self, step: int) -> int:
        """The seq of plan step ``step``."""
        return step + self.first_seq

    def step_of(self, seq: int) -> int:
        """The plan step of ``seq`` (the home item counts as the first step)."""
        return max(seq - self.first_seq, 0)

    def valid(self, seq: int) -> bool:
        """True if ``seq`` names a stored item a mission can be set to (home included)."""
        return self.first_seq <= seq < self.count or (seq == 0 and self.count > 0)


def decode_plan(items: Sequence[MavItem], home: Home, cruise_speed_m_s: float,
                acceptance_radius_m: float) -> tuple[Plan, SeqMap]:
    """The plan a non-empty upload describes and its numbering.

    ``cruise_speed_m_s`` / ``acceptance_radius_m`` fill in what the items do not set (the
    plan is marked so that later settings apply).  Raises ``MissionCodecError`` (a
    ValueError) naming the first item the vehicle cannot fly.
    """
    items = list(items)
    d = decode_mav_items(items, home, seq0_is_home=True,
                         acceptance_radius_m=acceptance_radius_m)
    mission = d.mission if d.speed_set else replace(d.mission, speed_m_s=cruise_speed_m_s)
    plan = Plan(mission, d.flies_nothing, default_speed=not d.speed_set,
                default_radius=not d.radius_set)
    return plan, SeqMap(d.first, len(items))


class MissionBridge:
    """The vehicle's plan as MAVLink numbers it (see the module docstring)."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self._plan: Plan | None = None
        self._seqs: SeqMap | None = None

    @property
    def seqs(self) -> SeqMap | None:
        """Numbering of the vehicle's plan (None without one).  A plan the vehicle got
        other than through ``load`` is numbered from seq 0."""
        plan = self.vehicle.plan
        if plan is None:
            return None
        if plan is self._plan and self._seqs is not None:
            return self._seqs
        return SeqMap(0, plan.length)

    def load(self, items: Sequence[MavItem], now_s: float) -> Outcome:
        """Give the vehicle the plan of newly stored ``items`` (empty: no mission)."""
        v = self.vehicle
        v.step(now_s)
        old = self.seqs
        old_seq = 0 if old is None else old.seq_of(v.current_step)
        plan = seqs = None
        error = ""
        if items:
            s = v.settings
            try:
                plan, seqs = decode_plan(items, v.home, s.cruise_speed_m_s,
                                         s.acceptance_radius_m)
            except ValueError as exc:  # MissionCodecError is a ValueError
                error = str(exc)
        self._plan, self._seqs = plan, seqs
        # A mission flying in AUTO goes on at the first flown item at or after its seq.
        resume = None if seqs is None else seqs.step_of(old_seq)
        return v.load_plan(plan, now_s, error=error, resume_step=resume)

    # -- numbers ---------------------------------------------------------------------

    def seq_of(self, step: int) -> int:
        """The seq of plan step ``step`` of the vehicle's plan."""
        seqs = self.seqs
        return step if seqs is None else seqs.seq_of(step)

    @property
    def current_seq(self) -> int:
        """MISSION_CURRENT.seq (0 without a plan)."""
        seqs = self.seqs
        return 0 if seqs is None else seqs.seq_of(self.vehicle.current_step)

    @property
    def total(self) -> int:
        """MISSION_CURRENT.total (UINT16_MAX without a plan)."""
        seqs = self.seqs
        return UINT16_MAX if seqs is None else seqs.total

    # -- commands --------------------------------------------------------------------

    def set_current(self, seq: int, now_s: float, reset: bool = False) -> Outcome:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT: make ``seq`` current."""
        v = self.vehicle
        v.step(now_s)
        seqs = self.seqs
        if seqs is None:
            return v.set_mission_current(0, now_s, reset)  # refused: says why
        if reset:
            seq = seqs.first_seq
        if not seqs.valid(seq):
            return v.refuse(f"Set current refused: no item {seq} "
                            f"(items {seqs.first_seq}..{seqs.count - 1})")
        return v.set_mission_current(seqs.step_of(seq), now_s, reset)

    def start(self, now_s: float, first_seq: int | None = None) -> Outcome:
        """MISSION_START: AUTO, from ``first_seq`` if given (> 0), else resume or restart."""
        v = self.vehicle
        v.step(now_s)
        seqs = self.seqs
        if seqs is None or first_seq is None or first_seq <= 0:
            return v.start_mission(now_s)
        result = self.set_current(first_seq, now_s)
        return v.start_mission(now_s) if result.ok else result
