"""Fly a whole mission offline (no sockets, no clock) and measure how well it tracked.

The navigator hands out reference segments; the flight runs them in numba chunks as
long as the segment allows (motion phases) or in short slices while waiting to arrive or
land.  The result holds the time series and the metrics of ``autopilot fly``.

A mission with a geofence flies it enforced (FENCE_ENABLE 1 and ArduCopter's other FENCE_*
defaults unless ``fence_settings`` says otherwise): the position is checked after every
chunk (chunks of at most ``FENCE_CHUNK_S``) with ``autopilot.mission.areas.BreachWatch``, the
check the vehicle makes, and a new breach is recorded (``fence_breaches``, ArduPilot's
text) and answered with FENCE_ACTION's recovery: an RTL to the nearest rally point or home
(RALLY_* rule, as the vehicle) or a landing.  The mission's own RTL items go to the rally
points too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from autopilot.control.layout import R_YAW, REF_SIZE
from autopilot.estimation.output_predictor import NAV_SIZE
from autopilot.flight.closed_loop import (
    LOG_EULER,
    LOG_PITCH_CMD,
    LOG_POS,
    LOG_ROLL_CMD,
    LOG_SIZE,
    REASON_DIVERGED,
)
from autopilot.flight.flight import Flight
from autopilot.flight.navigator import NavEvent, Navigator, NavSettings
from autopilot.flight.stepping import (
    MAX_CHUNK_S,
    advance_chunk,
)
from autopilot.metrics.tracking import tracking_metrics
from autopilot.mission.areas import (
    ACTION_LAND,
    ACTION_RTL,
    BreachWatch,
    FenceSettings,
    RallySettings,
    breach_message,
)
from autopilot.mission.flight_time import default_time_limit
from autopilot.mission.items.land import Land
from autopilot.mission.items.rtl import ReturnToLaunch, rtl_item, with_rtl
from autopilot.mission.model import Mission

FENCE_CHUNK_S = 0.5
"""Longest chunk (s) between two fence checks (the vehicle's ``MAX_CHUNK_S``)."""


@dataclass
class FlightRecord:
    """Time series of one flight and the events along it."""

    t_s: np.ndarray
    log: np.ndarray
    ref: np.ndarray
    events: list[NavEvent] = field(default_factory=list)
    completed: bool = False
    reason: str = ""
    fence_breaches: list[tuple[float, str]] = field(default_factory=list)
    sensing: str = "ideal"
    estimate: np.ndarray = field(default_factory=lambda: np.zeros((0, NAV_SIZE)))
    """Realistic sensing: the filter's estimate per row (position, velocity, quaternion)."""

    def estimate_rms_error_m(self) -> float | None:
        """rms 3-D distance (m) of the estimated from the true position; None if ideal."""
        if len(self.estimate) == 0:
            return None
        d = self.estimate[:, 0:3] - self.log[:, LOG_POS:LOG_POS + 3]
        return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))

    def errors(self) -> np.ndarray:
        """Per-channel absolute errors (n, 6): x, y, z (m), roll, pitch, yaw (rad).

        The reference is clamped at the ground: a landing reference that runs below it
        is not counted as error.
        """
        ref = self.ref.copy()
        ref[:, 2] = np.minimum(ref[:, 2], 0.0)
        e = np.empty((len(self.t_s), 6))
        e[:, 0:3] = np.abs(ref[:, 0:3] - self.log[:, LOG_POS:LOG_POS + 3])
        e[:, 3] = np.abs(self.log[:, LOG_ROLL_CMD] - self.log[:, LOG_EULER])
        e[:, 4] = np.abs(self.log[:, LOG_PITCH_CMD] - self.log[:, LOG_EULER + 1])
        dyaw = ref[:, R_YAW] - self.log[:, LOG_EULER + 2]
        e[:, 5] = np.abs((dyaw + math.pi) % (2 * math.pi) - math.pi)
        return e

    def metrics(self) -> dict[str, float]:
        """rms and max 3-D position error (m) and eq. 40 ITAE over the flight."""
        return tracking_metrics(self.t_s, self.errors())


def needs_landing(mission: Mission) -> bool:
    """True if the mission's flight ends on the ground."""
    return bool(mission.items) and isinstance(mission.items[-1], Land | ReturnToLaunch)


def fly_mission(mission: Mission, flight: Flight, nav_settings: NavSettings | None = None,
                max_time_s: float | None = None, fence_settings: FenceSettings | None = None,
                rally_settings: RallySettings | None = None) -> FlightRecord:
    """Fly ``mission`` from the flight's present state until done, landed or out of time
    (with its fence enforced and its rally points used, see the module docstring)."""
    nav_settings = nav_settings or NavSettings()
    fs = fence_settings or FenceSettings(enable=1 if mission.fence is not None else 0)
    rtl = rtl_item(mission.rally, rally_settings or RallySettings(), fs)
    mission = with_rtl(mission, rtl)
    watch = BreachWatch() if fs.enable != 0 else None
    nav = Navigator(mission, nav_settings)
    if max_time_s is None:
        max_time_s = default_time_limit(mission)
    dt = flight.dt_s
    events = nav.start(flight.t_s, flight.est_pos_ned, flight.est_euler_rad[2])
    logs: list[np.ndarray] = []
    estimates: list[np.ndarray] = []
    refs: list[np.ndarray] = []
    times: list[np.ndarray] = []
    reason = "time limit"
    fence_breaches: list[tuple[float, str]] = []
    t_end = flight.t_s + max_time_s
    while flight.t_s < t_end - 0.5 * dt:
        if nav.done:
            reason = "done"
            break
        chunk = advance_chunk(nav, flight, t_end,
                              max_chunk_s=FENCE_CHUNK_S if watch is not None else MAX_CHUNK_S)
        logs.append(chunk.result.log)
        estimates.append(chunk.result.estimate)
        refs.append(chunk.ref)
        times.append(chunk.t_s)
        if chunk.result.reason == REASON_DIVERGED:
            reason = "diverged"
            break
        events += chunk.events
        if watch is not None and not chunk.landed:
            n, e, d = (float(v) for v in flight.est_pos_ned)
            new = watch.check(n, e, -d, mission.fence, fs)
            if new and not nav.landing:
                text = breach_message(new)
                recovery = {ACTION_RTL: rtl, ACTION_LAND: Land()}.get(fs.recovery)
                if recovery is not None and nav.mission.name != "fence recovery":
                    nav = Navigator(Mission("fence recovery", (recovery,),
                                            speed_m_s=mission.speed_m_s,
                                            acceptance_radius_m=mission.acceptance_radius_m),
                                    nav_settings)
                    events += nav.start(flight.t_s, flight.est_pos_ned,
                                        flight.est_euler_rad[2])
                    text += ": " + ("RTL" if recovery is rtl else "LAND")
                fence_breaches.append((flight.t_s, text))
    rec = FlightRecord(t_s=np.concatenate(times) if times else np.zeros(0),
                       log=np.concatenate(logs) if logs else np.zeros((0, LOG_SIZE)),
                       ref=np.concatenate(refs) if refs else np.zeros((0, REF_SIZE)),
                       events=events, fence_breaches=fence_breaches,
                       sensing=flight.sensing_name,
                       estimate=np.concatenate(estimates) if flight.sensing is not None
                       else np.zeros((0, NAV_SIZE)))
    recovered = nav.mission.name == "fence recovery"
    rec.completed = (nav.done and not recovered
                     and (nav.landed_at_end or not needs_landing(mission)))
    rec.reason = f"fence breach ({fence_breaches[0][1]})" if recovered else reason
    return rec
