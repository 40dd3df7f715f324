"""Advance a reference source and a Flight together, one numba chunk at a time.

This is the stepping pattern shared by the offline flyer (``autopilot.flight.fly``) and the
real-time vehicle (``autopilot.vehicle.vehicle``): pick a span (the rest of a motion segment, or
a short slice while waiting to arrive or land), sample the reference on the exact
control grid ``t = k * dt``, fly it (stopping early on touchdown during a landing phase),
then let the source see where the vehicle got to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from autopilot.control.layout import R_YAW, REF_SIZE
from autopilot.flight.closed_loop import REASON_DIVERGED, REASON_LANDED, STOP_LANDED, STOP_NONE
from autopilot.flight.flight import ChunkResult, Flight
from autopilot.flight.navigator import NavEvent, Navigator

SLICE_S = 0.1
"""Span (s) flown while waiting on a condition (arrival, touchdown, open segments)."""
MAX_CHUNK_S = 20.0
"""Longest span (s) flown in one numba call."""
LAND_REST_S = 0.3
"""Time (s) resting on the ground with low thrust that counts as landed."""
LAND_THRUST_FRACTION = 0.75
"""Thrust below this fraction of m*g counts as low for landing detection."""
GROUND_REST_DEPTH_M = 5.0
"""Depth (m) below the ground of the reference a vehicle resting disarmed flies: its
control law asks for less than the ground idle thrust, so the rotors stay still
(``closed_loop_step``'s ground idle) while its sensors sample and its filter runs."""


class ReferenceSource(Protocol):
    """What a flight can follow: a Navigator, or the vehicle's guided/hold targets."""

    def reference(self, t_s: np.ndarray) -> np.ndarray:
        """Reference rows (len(t_s), 13) at absolute times ``t_s``."""

    def segment_end_s(self) -> float:
        """Absolute time the present motion ends (inf for open-ended ones)."""

    def update(self, t_s: float, pos_ned: np.ndarray, vel_ned: np.ndarray,
               landed: bool) -> list[NavEvent]:
        """See where the vehicle is at ``t_s``; return what happened."""


@dataclass
class Chunk:
    """One advance: times and references flown, the flight's result, the source's events."""

    t_s: np.ndarray
    ref: np.ndarray
    result: ChunkResult
    events: list[NavEvent] = field(default_factory=list)
    landed: bool = False


def is_landing(source: ReferenceSource) -> bool:
    """True while ``source`` is a Navigator in a phase that ends on touchdown."""
    return isinstance(source, Navigator) and source.landing


def control_index(flight: Flight) -> int:
    """The flight's time as a whole number of control periods."""
    return int(round(flight.t_s / flight.dt_s))


def advance_chunk(source: ReferenceSource, flight: Flight, t_limit_s: float, *,
                  log: bool = True, max_chunk_s: float = MAX_CHUNK_S) -> Chunk:
    """Fly one chunk of ``source`` from the flight's time, ending at ``t_limit_s`` at most.

    At least one control period is flown.  The flight's clock is kept exact: after the
    call ``flight.t_s == k * dt`` for the whole number of periods ``k`` flown so far.
    """
    dt = flight.dt_s
    k0 = control_index(flight)
    t0 = k0 * dt
    remaining = source.segment_end_s() - t0
    if math.isfinite(remaining) and remaining > SLICE_S:
        span = min(remaining, max_chunk_s)
    else:
        span = min(SLICE_S, max_chunk_s)
    span = min(span, t_limit_s - t0)
    n = max(1, int(round(span / dt)))
    t = (k0 + np.arange(1, n + 1)) * dt
    ref = source.reference(t)
    landing = is_landing(source)
    res = flight.advance(ref, log=log, stop_rule=STOP_LANDED if landing else STOP_NONE,
                         stop_arg=(LAND_REST_S, LAND_THRUST_FRACTION))
    flight.t_s = (k0 + res.steps) * dt
    landed = res.reason == REASON_LANDED
    events: list[NavEvent] = []
    if res.reason != REASON_DIVERGED:  # a diverged state tells the source nothing
        events = source.update(flight.t_s, flight.est_pos_ned, flight.est_vel_ned, landed)
    return Chunk(t_s=t[:res.steps], ref=ref[:res.steps], result=res, events=events,
                 landed=landed)


def rest_on_ground(flight: Flight, t_limit_s: float, *,
                   max_chunk_s: float = MAX_CHUNK_S) -> None:
    """Fly the whole periods up to ``t_limit_s`` resting on the ground, rotors still
    (``GROUND_REST_DEPTH_M``): with realistic sensing the sensors sample the vehicle
    standing and the filter runs, as on a vehicle waiting to arm (ArduPilot's GPS and
    EKF work on the ground).  The clock is kept exact as by ``advance_chunk``."""
    dt = flight.dt_s
    k_end = int(math.floor(t_limit_s / dt + 1e-6))
    most = max(1, int(round(max_chunk_s / dt)))
    while (k0 := control_index(flight)) < k_end:
        n = min(k_end - k0, most)
        ref = np.zeros((n, REF_SIZE))
        ref[:, 0], ref[:, 1] = flight.x[0], flight.x[1]
        ref[:, 2] = GROUND_REST_DEPTH_M
        ref[:, R_YAW] = flight.euler_rad[2]
        res = flight.advance(ref, log=False)
        flight.t_s = (k0 + max(1, res.steps)) * dt
