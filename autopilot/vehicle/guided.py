"""GUIDED commands' checks and what they fly: takeoff, reposition, streamed targets.

Each ``*_problem`` function returns why a command is refused ('' if it is not); the
vehicle checks its mode and state itself.  Positions are NED metres from home.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.control.layout import R_POS, R_YAW
from autopilot.flight.targets import Target
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Mission

MAX_TAKEOFF_ALT_M = 1000.0
MAX_TARGET_RANGE_M = 10_000.0

Vec3 = tuple[float, float, float]


def takeoff_problem(alt_m: float) -> str:
    """Why a takeoff to ``alt_m`` above home is refused ('' if it is not)."""
    if not (math.isfinite(alt_m) and 0.0 < alt_m <= MAX_TAKEOFF_ALT_M):
        return f"Takeoff: altitude must be in (0, {MAX_TAKEOFF_ALT_M:g}] m, got {alt_m}"
    return ""


def reposition_problem(north_m: float, east_m: float, alt_m: float | None,
                       speed_m_s: float | None, yaw_deg: float | None) -> str:
    """Why a reposition to this point is refused ('' if it is not)."""
    values = [north_m, east_m] + [v for v in (alt_m, speed_m_s, yaw_deg) if v is not None]
    if not all(math.isfinite(v) for v in values):
        return "Reposition: non-finite field"
    if max(abs(north_m), abs(east_m)) > MAX_TARGET_RANGE_M:
        return f"Reposition: point more than {MAX_TARGET_RANGE_M:g} m from home"
    if alt_m is not None and not 0.0 <= alt_m <= MAX_TAKEOFF_ALT_M:
        return f"Reposition: altitude {alt_m:g} m out of range"
    return ""


def reposition_mission(north_m: float, east_m: float, alt_m: float, speed_m_s: float,
                       yaw_deg: float | None, acceptance_radius_m: float) -> Mission:
    """The one-waypoint mission a reposition flies (then holding there)."""
    wp = Waypoint(north_m=float(north_m), east_m=float(east_m), alt_m=float(alt_m),
                  yaw_deg=yaw_deg)
    return Mission("reposition", (wp,), speed_m_s=speed_m_s,
                   acceptance_radius_m=acceptance_radius_m)


def target_problem(pos_ned: Vec3 | None, vel_ned: Vec3 | None, acc_ned: Vec3 | None,
                   yaw_rad: float | None, yaw_rate_rad_s: float | None) -> str:
    """Why a streamed target is ignored ('' if it is not)."""
    for vec in (pos_ned, vel_ned, acc_ned):
        if vec is not None and not all(math.isfinite(v) for v in vec):
            return "non-finite target"
    if pos_ned is not None and max(abs(v) for v in pos_ned) > MAX_TARGET_RANGE_M:
        return f"target more than {MAX_TARGET_RANGE_M:g} m from home"
    for v in (yaw_rad, yaw_rate_rad_s):
        if v is not None and not math.isfinite(v):
            return "non-finite target"
    return ""


def make_target(t_s: float, ref_now: np.ndarray, pos_ned: Vec3 | None, vel_ned: Vec3 | None,
                acc_ned: Vec3 | None, yaw_rad: float | None, yaw_rate_rad_s: float | None,
                timeout_s: float) -> Target:
    """The target to follow from ``t_s``; unset position and yaw come from the reference
    row ``ref_now`` (where the vehicle is asked to be now), unset rates are zero."""
    pos = tuple(ref_now[R_POS:R_POS + 3]) if pos_ned is None else tuple(pos_ned)
    yaw = float(ref_now[R_YAW]) if yaw_rad is None else float(yaw_rad)
    zero = (0.0, 0.0, 0.0)
    return Target(t_s=t_s, pos_ned=tuple(float(v) for v in pos),
                  vel_ned=tuple(vel_ned) if vel_ned is not None else zero,
                  acc_ned=tuple(acc_ned) if acc_ned is not None else zero,
                  yaw_rad=yaw, yaw_rate_rad_s=yaw_rate_rad_s or 0.0, timeout_s=timeout_s)
