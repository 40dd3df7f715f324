"""The metrics of one offline flight, from its record: one function for `fly` and campaigns.

``flight_metrics`` is what ``autopilot fly --json`` prints (besides the names and the
wall time) and what a campaign stores per flight, so the two cannot drift apart.

Time spent saturated (``saturated_s``): the flight record logs U1..U4 and the attitude
target, not the limiter's state, so it is computed from them: a control period counts
as saturated when the vehicle is airborne (not resting on the ground) and the thrust U1
is at its limit (>= 99.9 % of ``thrust_max_n``, or <= 0), a torque |U2|, |U3|, |U4| is at
its limit (>= 99.9 % of it), or the commanded roll or pitch target is at the tilt limit
(>= 99.9 % of ``tilt_max_rad``).  The sum is periods times the control period, s.

Control effort (``effort_tv_per_channel_nm_s``, ``effort_tv_nm_s``): the total variation
of each torque U2, U3, U4 per airborne second, a measure of how much the controller
chatters.  With A the set of logged periods i flown airborne and dt the control period,

    TV_k = sum over i with i and i+1 both in A of |U_k[i+1] - U_k[i]|        (N·m)
    effort_k = TV_k / (|A| dt)                                          (N·m/s)

for k = 2, 3, 4; ``effort_tv_nm_s`` is effort_2 + effort_3 + effort_4.  A step into or
out of a period on the ground (the takeoff's first command, touchdown) is not counted.
No airborne period: 0.  A torque that swings between +a and -a at f Hz scores 4 a f.
"""

from __future__ import annotations

import numpy as np

from autopilot.flight.closed_loop import (
    LOG_GROUND,
    LOG_PITCH_CMD,
    LOG_POS,
    LOG_ROLL_CMD,
    LOG_U,
)
from autopilot.flight.fly import FlightRecord
from sim.params import Limits

AT_LIMIT = 0.999
"""A value counts as at its limit from this fraction of the limit on."""


def airborne_mask(log: np.ndarray) -> np.ndarray:
    """Boolean (n,): the logged control periods flown airborne (not resting on the ground)."""
    return log[:, LOG_GROUND] < 0.5


def saturated_mask(log: np.ndarray, limits: Limits) -> np.ndarray:
    """Boolean (n,): the logged control periods flown saturated (module docstring)."""
    u = log[:, LOG_U:LOG_U + 4]
    airborne = airborne_mask(log)
    sat = (u[:, 0] >= AT_LIMIT * limits.thrust_max_n) | (u[:, 0] <= 0.0)
    for col, lim in ((1, limits.roll_torque_max_nm), (2, limits.pitch_torque_max_nm),
                     (3, limits.yaw_torque_max_nm)):
        sat |= np.abs(u[:, col]) >= AT_LIMIT * lim
    tilt = AT_LIMIT * limits.tilt_max_rad
    sat |= (np.abs(log[:, LOG_ROLL_CMD]) >= tilt) | (np.abs(log[:, LOG_PITCH_CMD]) >= tilt)
    return sat & airborne


def effort_tv_per_s(log: np.ndarray, control_dt_s: float) -> np.ndarray:
    """(3,) N·m/s: the total variation per airborne second of U2, U3, U4 (module
    docstring); zeros when no period was flown airborne."""
    airborne = airborne_mask(log)
    seconds = np.count_nonzero(airborne) * control_dt_s
    if seconds <= 0:
        return np.zeros(3)
    steps = np.abs(np.diff(log[:, LOG_U + 1:LOG_U + 4], axis=0))
    both = airborne[1:] & airborne[:-1]
    return steps[both].sum(axis=0) / seconds


def flight_metrics(rec: FlightRecord, limits: Limits, control_dt_s: float) -> dict:
    """completed, stop_reason, duration_s, rms/max error (m), ITAE (eq. 40, total and per
    channel), final position NED (m), items reached, time saturated (s) and control
    effort (N·m/s, total and per torque U2, U3, U4) of a flight."""
    m = rec.metrics()
    final = rec.log[-1, LOG_POS:LOG_POS + 3].tolist() if len(rec.log) else [0.0, 0.0, 0.0]
    saturated = int(np.count_nonzero(saturated_mask(rec.log, limits))) if len(rec.log) else 0
    effort = effort_tv_per_s(rec.log, control_dt_s)
    return {"completed": bool(rec.completed), "stop_reason": rec.reason,
            "duration_s": float(rec.t_s[-1]) if len(rec.t_s) else 0.0,
            "rms_error_m": m["rms_error_m"], "max_error_m": m["max_error_m"],
            "itae": m["itae"], "itae_per_channel": m.get("itae_per_channel"),
            "final_pos_ned": [float(v) for v in final],
            "items_reached": sum(1 for e in rec.events if e.kind == "reached"),
            "saturated_s": saturated * control_dt_s,
            "effort_tv_nm_s": float(effort.sum()),
            "effort_tv_per_channel_nm_s": [float(v) for v in effort],
            "sensors": rec.sensing, "estimate_rms_error_m": rec.estimate_rms_error_m()}
