"""A mission file as the GCS uploads and flies it: MAVLink items plus guided legs.

MAVLink has no mission item for the paper's Lissajous curve, so the GCS flies it
itself. Each ``lissajous`` item is uploaded as two placeholder items:

1. NAV_WAYPOINT at the curve's first point: AUTO flies the transit there at cruise
   speed, as the offline navigator does;
2. NAV_LOITER_TIME at that point, for the curve's duration plus ``HOLD_MARGIN_S``.

When the loiter item becomes current (MISSION_CURRENT) the GCS switches to GUIDED and
streams SET_POSITION_TARGET_LOCAL_NED (position, velocity and acceleration of the
item's ``autopilot.mission.lissajous`` curve, the same curve the offline ``autopilot fly``
flies), then sets the mission's current item to the one after the loiter and switches
back to AUTO, which flies the rest. If the GCS goes away mid-mission, the vehicle just
holds at the curve's start for that time and then carries on with the mission: the
placeholder is safe on its own. Other items go through
``autopilot.mission.codec``. The default frame is MAV_FRAME_LOCAL_NED, so a file's
x/y/z mean metres from the vehicle's home whatever its home coordinates are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from autopilot.mission.areas import Geofence
from autopilot.mission.codec import mission_to_mav_items
from autopilot.mission.items.change_speed import ChangeSpeed
from autopilot.mission.items.command import Command
from autopilot.mission.items.condition_yaw import ConditionYaw
from autopilot.mission.items.delay import Delay
from autopilot.mission.items.jump import Jump
from autopilot.mission.items.land import Land
from autopilot.mission.items.land_start import LandStart
from autopilot.mission.items.lissajous import Lissajous, lissajous_curve
from autopilot.mission.items.loiter_turns import LoiterTurns
from autopilot.mission.items.loiter_unlimited import LoiterUnlimited
from autopilot.mission.items.registry import plan_row
from autopilot.mission.items.roi import SetRoi
from autopilot.mission.items.roi_none import RoiNone
from autopilot.mission.items.rtl import ReturnToLaunch
from autopilot.mission.items.spline_waypoint import SplineWaypoint
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import CMD_NAV_LOITER_TIME, Waypoint
from autopilot.mission.lissajous import LissajousCurve
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission, MissionItem

HOLD_MARGIN_S = 30.0
RTL_ALT_M = 5.0
"""The vehicle's default lowest RTL altitude (m; its RTL_ALT parameter, 500 cm)."""


@dataclass(frozen=True)
class GuidedLeg:
    """A curve the GCS streams: from ``hold_seq`` current until done, then ``resume_seq``."""

    file_index: int
    hold_seq: int
    resume_seq: int
    curve: LissajousCurve


@dataclass(frozen=True)
class UploadPlan:
    """The MAVLink items of a mission and how they map back to the file's items."""

    mission: Mission
    items: tuple[MavItem, ...]
    item_of_seq: tuple[int | None, ...]
    legs: tuple[GuidedLeg, ...]

    def leg_at(self, seq: int | None) -> GuidedLeg | None:
        """The guided leg whose loiter placeholder is item ``seq``."""
        return next((leg for leg in self.legs if leg.hold_seq == seq), None)

    def file_index(self, seq: int | None) -> int | None:
        """The file item that MAVLink item ``seq`` belongs to (None for the speed item)."""
        if seq is None or not 0 <= seq < len(self.item_of_seq):
            return None
        return self.item_of_seq[seq]


def _encode_one(mission: Mission, item: MissionItem, home: Home, frame: str) -> list[MavItem]:
    """One item's MAVLink items (the codec puts the cruise speed first: dropped)."""
    single = replace(mission, items=(item,))
    return mission_to_mav_items(single, home, frame)[1:]


def build_plan(mission: Mission, frame: str = "local", home: Home | None = None) -> UploadPlan:
    """The upload plan of ``mission`` (see module doc); seq numbers from 0. A jump's
    DO_JUMP goes to the first MAVLink item of its target (a lissajous item's transit)."""
    origin = home or mission.home or Home()
    first = mission_to_mav_items(replace(mission, items=()), origin, frame)  # cruise speed
    items: list[MavItem] = list(first)
    owner: list[int | None] = [None] * len(first)
    legs: list[GuidedLeg] = []
    jumps: list[tuple[int, int]] = []  # (seq of a DO_JUMP, its target file item)
    for index, item in enumerate(mission.items):
        if isinstance(item, Lissajous):
            curve = lissajous_curve(item)
            north, east, _down = curve.start_ned
            transit = Waypoint(north, east, item.alt_m, yaw_deg=item.yaw_deg)
            (wp,) = _encode_one(mission, transit, origin, frame)
            hold = replace(wp, command=CMD_NAV_LOITER_TIME,
                           param1=float(math.ceil(curve.duration_s + HOLD_MARGIN_S)),
                           param2=0.0, param3=0.0, param4=0.0)
            hold_seq = len(items) + 1
            part = [wp, hold]
            legs.append(GuidedLeg(index, hold_seq, hold_seq + 1, curve))
        elif isinstance(item, Jump):  # its target is patched below, once seqs are known
            if not 0 <= item.target < len(mission.items):
                raise ValueError(f"item {index + 1} (jump): jump to item {item.target + 1}, "
                                 f"but the mission has {len(mission.items)} items")
            part = _encode_one(mission, replace(item, target=0), origin, frame)
            jumps.append((len(items), item.target))
        else:
            part = _encode_one(mission, item, origin, frame)
        items += part
        owner += [index] * len(part)
    first_seq = {}
    for seq, index in enumerate(owner):
        if index is not None:
            first_seq.setdefault(index, seq)
    for seq, target in jumps:  # DO_JUMP param1: the target item's first MAVLink seq
        items[seq] = replace(items[seq], param1=float(first_seq[target]))
    items = [replace(it, seq=i) for i, it in enumerate(items)]
    return UploadPlan(mission, tuple(items), tuple(owner), tuple(legs))


def planned_path(mission: Mission, rtl_alt_m: float = RTL_ALT_M,
                 curve_points: int = 400) -> list[tuple[float, float, float]]:
    """The planned track as (north_m, east_m, alt_m) vertices, from home on the ground;
    RTL returns at ``rtl_alt_m`` (m) or higher."""
    rtl_alt = rtl_alt_m
    here = (0.0, 0.0, 0.0)
    path = [here]
    for item in mission.items:
        if isinstance(item, Takeoff):
            here = (here[0], here[1], item.alt_m)
            path.append(here)
        elif isinstance(item, Waypoint):
            here = (item.north_m, item.east_m, item.alt_m)
            path.append(here)
        elif isinstance(item, Lissajous):
            curve = lissajous_curve(item)
            pos, _vel, _acc = curve.flown(np.linspace(0.0, curve.duration_s, curve_points))
            path += [(float(r[0]), float(r[1]), -float(r[2])) for r in pos]
            here = path[-1]
        elif isinstance(item, Land):
            if item.north_m is not None and item.east_m is not None:
                path.append((item.north_m, item.east_m, here[2]))
            here = (path[-1][0], path[-1][1], 0.0)
            path.append(here)
        elif isinstance(item, ReturnToLaunch):
            top = max(here[2], rtl_alt)
            path += [(here[0], here[1], top), (0.0, 0.0, top)]
            here = (0.0, 0.0, 0.0)
            path.append(here)
        elif isinstance(item, Delay):
            continue
        elif isinstance(item, LoiterTurns):
            here = _loiter_circle(path, item, here, curve_points)
        elif isinstance(item, (LoiterUnlimited, SplineWaypoint)):
            north = here[0] if item.north_m is None else item.north_m
            east = here[1] if item.east_m is None else item.east_m
            here = (north, east, item.alt_m)
            path.append(here)
        elif not isinstance(item, KNOWN_ITEMS):  # a newer kind: a vertex if it has one
            target = _flies_to(item, here)
            if target is not None:
                here = target
                path.append(here)
    return path


DEFAULT_CIRCLE_RADIUS_M = 10.0
"""ArduCopter's CIRCLE_RADIUS default (m): a LOITER_TURNS radius of 0 means it."""
KNOWN_ITEMS = (Takeoff, Waypoint, Lissajous, Land, ReturnToLaunch, Delay, ChangeSpeed,
               LoiterUnlimited, LoiterTurns, SplineWaypoint, ConditionYaw, SetRoi, RoiNone,
               Jump, LandStart, Command)
"""Item classes this module knows; ``planned_path`` draws others by their position."""


def _loiter_circle(path: list[tuple[float, float, float]], item: LoiterTurns,
                   here: tuple[float, float, float], points: int
                   ) -> tuple[float, float, float]:
    """Append a LOITER_TURNS circle (one lap drawn, entered at its north point)."""
    north = here[0] if item.north_m is None else item.north_m
    east = here[1] if item.east_m is None else item.east_m
    r = item.radius_m or DEFAULT_CIRCLE_RADIUS_M
    sign = 1.0 if item.clockwise else -1.0
    n = max(8, points // 8)
    path += [(north + r * math.cos(2 * math.pi * k / n),
              east + sign * r * math.sin(2 * math.pi * k / n), item.alt_m)
             for k in range(n + 1)]
    return path[-1]


def _flies_to(item: Any, here: tuple[float, float, float]
              ) -> tuple[float, float, float] | None:
    """(north, east, alt) an item of an unknown class flies to: its ``north_m``/``east_m``
    and ``alt_m`` (or the present altitude); None without a position."""
    north, east = getattr(item, "north_m", None), getattr(item, "east_m", None)
    if not _is_number(north) or not _is_number(east):
        return None
    alt = getattr(item, "alt_m", None)
    return (float(north), float(east), float(alt) if _is_number(alt) else here[2])


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def item_summary(item: MissionItem | Any) -> tuple[str, str, str, str, str]:
    """(kind, x, y, z, detail) strings for the mission table: the item kind's row
    (``autopilot.mission.items.registry.plan_row``); an item class the registry does not
    know shows its snake-case class name, its position and a readable detail."""
    return plan_row(item)


def fence_summary(fence: Geofence | None) -> str:
    """'1 inclusion polygon, 2 exclusion circles, return point', or 'none'."""
    if fence is None:
        return "none"
    parts = []
    for shapes, word in ((fence.polygons, "polygon"), (fence.circles, "circle")):
        for inclusion in (True, False):
            n = sum(1 for s in shapes if s.inclusion == inclusion)
            if n:
                parts.append(f"{n} {'inclusion' if inclusion else 'exclusion'} {word}"
                             + ("s" if n > 1 else ""))
    if fence.return_point is not None:
        parts.append("return point")
    return ", ".join(parts) or "none"
