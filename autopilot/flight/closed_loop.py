"""The closed loop: plant + control law + allocation (mixer), stepped in numba kernels.

This is the one implementation of a simulated flight step.  ``run_closed_loop`` flies a
single vehicle over a sampled reference (used by ``autopilot fly`` and by the real-time
autopilot, a chunk at a time); ``batch_itae`` flies a swarm of gain vectors on the same
step (used by the tuner).  Both call ``closed_loop_step``.

Log columns (``LOG_*``): pos_ned 0:3, vel_ned 3:6, euler 6:9, U1..U4 9:13,
commanded rotor speeds 13:16 (full plant; zero on the paper plant), tilt 16,
commanded roll 17, pitch 18, on-ground flag 19.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import prange

from autopilot.control import registry
from autopilot.control.allocation import mix
from autopilot.control.common import wrap_pi
from autopilot.control.layout import (
    C_G,
    C_GROUND_IDLE,
    C_MASS,
    CTRL_STATE_SIZE,
    MEAS_SIZE,
    R_YAW,
)
from autopilot.control.registry import control_law
from autopilot.flight.entry_table import entry_for
from sim.integrate import rk4_step_full, rk4_step_paper
from sim.jit import kernel
from sim.layout import PLANT_FULL, PLANT_PAPER
from sim.rigid_body import body_rates_to_euler_rates, quat_to_euler

LOG_SIZE = 20
LOG_POS = 0
LOG_VEL = 3
LOG_EULER = 6
LOG_U = 9
LOG_ROTORS = 13
LOG_TILT = 16
LOG_ROLL_CMD = 17
LOG_PITCH_CMD = 18
LOG_GROUND = 19

STOP_NONE, STOP_LANDED, STOP_REACHED = 0, 1, 2

REASON_END = 0
REASON_LANDED = 1
REASON_REACHED = 2
REASON_NONFINITE_CONTROL = 3
REASON_DIVERGED = 4

DIVERGED_M = 1.0e4


@kernel(inline=True)
def measure(kind: int, x: np.ndarray, meas: np.ndarray) -> None:
    """Fill the 12-vector measurement (pos, vel, euler, euler rates) from plant state."""
    for i in range(6):
        meas[i] = x[i]
    if kind == PLANT_PAPER:
        for i in range(6, 12):
            meas[i] = x[i]
    else:
        roll, pitch, yaw = quat_to_euler(x[6], x[7], x[8], x[9])
        meas[6], meas[7], meas[8] = roll, pitch, yaw
        rd, pd, yd = body_rates_to_euler_rates(roll, pitch, x[10], x[11], x[12])
        meas[9], meas[10], meas[11] = rd, pd, yd


@kernel(inline=True)
def closed_loop_step(plant: int, ctrl: int, x: np.ndarray, cstate: np.ndarray,
                     pp: np.ndarray, g: np.ndarray, cs: np.ndarray, ref: np.ndarray,
                     wind: np.ndarray, dt_ctrl: float, n_sub: int, meas: np.ndarray,
                     measured: bool, u: np.ndarray, act: np.ndarray) -> int:
    """One control period: measure, control (``ctrl`` a constant ``CTRL_TYPE``), allocate,
    ``n_sub`` RK4 plant steps.

    ``measured``: ``meas`` already holds ``measure(plant, x)`` (the caller measured the
    state after the previous step, for its log or its errors), so it is not measured
    twice: on the full plant that is three inverse trigonometric calls per period.

    Returns a bit set: 1 = resting on the ground after the step, 2 = the control law
    produced a non-finite command (a level, slightly sub-hover command was flown
    instead and the integrators were reset), 4 = ground idle: resting on the ground
    (the plant's ground contact holds it, as a weight-on-wheels switch would tell) while
    the control law asks for less than ``C_GROUND_IDLE`` of the hover thrust, so the
    rotors spool down to zero and the integrators reset, as ArduPilot does once its land
    detector trips.  Without it the attitude loop kept the rotors turning after a
    touchdown in wind (the mixer raises U1 to make torque) and the vehicle hopped and
    slid for minutes.
    """
    resting = x[2] >= 0.0 and x[5] == 0.0
    if not measured:
        measure(plant, x, meas)
    control_law(ctrl, meas, ref, g, cs, cstate, dt_ctrl, u)
    flags = 0
    if not (math.isfinite(u[0]) and math.isfinite(u[1]) and math.isfinite(u[2])
            and math.isfinite(u[3])):
        flags |= 2
        u[0] = 0.9 * cs[C_MASS] * cs[C_G]
        u[1] = 0.0
        u[2] = 0.0
        u[3] = 0.0
        for i in range(cstate.shape[0]):
            cstate[i] = 0.0
    if resting and u[0] < cs[C_GROUND_IDLE] * cs[C_MASS] * cs[C_G]:
        flags |= 4
        for i in range(4):
            u[i] = 0.0
        for i in range(cstate.shape[0]):
            cstate[i] = 0.0
    plant_in = u
    if plant == PLANT_FULL:
        mix(u, cs, act)
        plant_in = act
    dt = dt_ctrl / n_sub
    rest = False
    for _ in range(n_sub):
        # One entry per plant, each compiled on its own with the kind a constant (about
        # 1.7x faster than passing the kind through; see sim.integrate).
        if plant == PLANT_PAPER:
            rest = rk4_step_paper(x, plant_in, wind, pp, dt)
        else:
            rest = rk4_step_full(x, plant_in, wind, pp, dt)
    if rest:
        flags |= 1
    return flags


@kernel(inline=True)
def diverged(x: np.ndarray) -> bool:
    """A non-finite state or a position beyond ``DIVERGED_M``."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return True
    return abs(x[0]) > DIVERGED_M or abs(x[1]) > DIVERGED_M or abs(x[2]) > DIVERGED_M


@kernel(inline=True)
def log_row(plant: int, x: np.ndarray, meas: np.ndarray, u: np.ndarray, act: np.ndarray,
            cstate: np.ndarray, flags: int, row: np.ndarray) -> None:
    """Write one ``LOG_*`` row of the true state after a period (``meas`` is refilled
    with ``measure(plant, x)``)."""
    for k in range(6):
        row[k] = x[k]
    measure(plant, x, meas)
    row[6], row[7], row[8] = meas[6], meas[7], meas[8]
    for k in range(4):
        row[9 + k] = u[k]
    if plant == PLANT_FULL:
        row[13], row[14], row[15], row[16] = act[0], act[1], act[2], act[3]
    row[17] = cstate[6]
    row[18] = cstate[7]
    row[19] = 1.0 if flags & 1 else 0.0


@kernel(inline=True)
def stop_after(stop_rule: int, flags: int, x: np.ndarray, u: np.ndarray, last: np.ndarray,
               hover: float, stop_arg: np.ndarray, rest_time: float,
               dt_ctrl: float) -> tuple[int, float]:
    """(REASON_* to stop with, or -1 to fly on; the time rested so far) after a period,
    by ``stop_rule`` (``run_closed_loop``); ``last`` the reference's last row."""
    if diverged(x):
        return REASON_DIVERGED, rest_time
    if stop_rule == STOP_LANDED:
        if (flags & 1) and u[0] < stop_arg[1] * hover:
            rest_time += dt_ctrl
            if rest_time >= stop_arg[0]:
                return REASON_LANDED, rest_time
        else:
            rest_time = 0.0
    elif stop_rule == STOP_REACHED:
        d = math.sqrt((x[0] - last[0]) ** 2 + (x[1] - last[1]) ** 2
                      + (x[2] - last[2]) ** 2)
        v = math.sqrt(x[3] ** 2 + x[4] ** 2 + x[5] ** 2)
        if d < stop_arg[0] and v < stop_arg[1]:
            return REASON_REACHED, rest_time
    return -1, rest_time


@kernel(inline=True)
def _run_closed_loop_body(plant: int, ctrl: int, x: np.ndarray, cstate: np.ndarray,
                    pp: np.ndarray, g: np.ndarray, cs: np.ndarray, ref: np.ndarray,
                    wind: np.ndarray, dt_ctrl: float, n_sub: int, log: np.ndarray,
                    stop_rule: int, stop_arg: np.ndarray, status: np.ndarray) -> None:
    """Fly up to ``ref.shape[0]`` control periods, in place on ``x`` and ``cstate``.

    ref: (n, 13) reference per period; wind: (n, 3) or (1, 3) m/s; log: (n, LOG_SIZE) or
    (0, LOG_SIZE) for no log.  stop_rule STOP_LANDED stops after ``stop_arg[0]`` s resting
    on the ground with U1 below ``stop_arg[1]`` * m*g (``stop_arg[2]``, if present, carries
    the time already rested in and out, so chunks can be short); STOP_REACHED stops when within
    ``stop_arg[0]`` m of the last reference position and slower than ``stop_arg[1]`` m/s.
    status (int64, 3): [periods flown, reason code REASON_*, non-finite control count].
    """
    n = ref.shape[0]
    meas = np.zeros(MEAS_SIZE)
    u = np.zeros(4)
    act = np.zeros(4)
    do_log = log.shape[0] >= n
    wind_step = 1 if wind.shape[0] >= n else 0
    rest_time = stop_arg[2] if stop_arg.shape[0] > 2 else 0.0
    hover = cs[C_MASS] * cs[C_G]
    status[1] = REASON_END
    bad = 0
    i = 0
    while i < n:
        flags = closed_loop_step(plant, ctrl, x, cstate, pp, g, cs, ref[i],
                                 wind[i * wind_step], dt_ctrl, n_sub, meas, do_log and i > 0, u,
                                 act)
        if flags & 2:
            bad += 1
        if do_log:
            log_row(plant, x, meas, u, act, cstate, flags, log[i])
        i += 1
        reason, rest_time = stop_after(stop_rule, flags, x, u, ref[n - 1], hover, stop_arg,
                                       rest_time, dt_ctrl)
        if reason >= 0:
            status[1] = reason
            break
    status[0] = i
    status[2] = bad
    if stop_arg.shape[0] > 2:
        stop_arg[2] = rest_time


@kernel(inline=True)
def channel_errors(plant: int, x: np.ndarray, cstate: np.ndarray, ref: np.ndarray,
                   meas: np.ndarray, err: np.ndarray) -> None:
    """Absolute tracking errors of the six channels (m, m, m, rad, rad, rad)."""
    measure(plant, x, meas)
    err[0] = abs(ref[0] - x[0])
    err[1] = abs(ref[1] - x[1])
    err[2] = abs(ref[2] - x[2])
    err[3] = abs(cstate[6] - meas[6])
    err[4] = abs(cstate[7] - meas[7])
    d = ref[R_YAW] - meas[8]
    err[5] = abs(wrap_pi(d))


@kernel(inline=True)
def itae_add(i: int, dt_ctrl: float, err: np.ndarray, prev: np.ndarray,
             weights: np.ndarray, per_channel: np.ndarray, running: float) -> float:
    """Add period ``i``'s trapezoid of t*|e| (eq. 40; ``prev`` the errors at its start,
    ``err`` at its end, then ``prev`` = ``err``) to ``per_channel`` and return
    ``running`` plus its weighted sum (added channel by channel, in order)."""
    t_prev = i * dt_ctrl
    t_now = (i + 1) * dt_ctrl
    for k in range(6):
        area = 0.5 * dt_ctrl * (t_prev * prev[k] + t_now * err[k])
        per_channel[k] += area
        running += weights[k] * area
        prev[k] = err[k]
    return running


@kernel(inline=True)
def _itae_run_body(plant: int, ctrl: int, x0: np.ndarray, pp: np.ndarray, g: np.ndarray,
             cs: np.ndarray, ref: np.ndarray, wind: np.ndarray, dt_ctrl: float, n_sub: int,
             weights: np.ndarray, penalty: float, ceiling: float,
             per_channel: np.ndarray) -> tuple[float, int]:
    """Fly one gain vector from ``x0`` over ``ref`` (one row per period) in ``wind``
    ((n, 3) m/s NED, one row per period, or (1, 3) held).

    Returns (cost, control periods flown).  The cost is the weighted eq. 40 sum over
    channels of the trapezoid integral of t*|e(t)| on the control grid (t from 0 at the
    first row); ``per_channel`` (6,) gets each channel's integral.  A diverging or
    non-finite run returns ``penalty``.  The integrand is never negative, so the running
    sum only grows: once it exceeds ``ceiling`` the run stops and returns that partial
    sum, a lower bound that is itself above ``ceiling`` (pass ``inf`` for the exact cost).
    The PSO passes each particle's personal best: a cost above it changes nothing.
    """
    x = x0.copy()
    cstate = np.zeros(CTRL_STATE_SIZE)
    meas = np.zeros(MEAS_SIZE)
    u = np.zeros(4)
    act = np.zeros(4)
    err = np.zeros(6)
    n = ref.shape[0]
    wind_step = 1 if wind.shape[0] >= n else 0
    for k in range(6):
        per_channel[k] = 0.0
    # t = 0 contributes nothing to the trapezoid (weight t = 0).
    prev = np.zeros(6)
    running = 0.0
    for i in range(n):
        flags = closed_loop_step(plant, ctrl, x, cstate, pp, g, cs, ref[i],
                                 wind[i * wind_step], dt_ctrl, n_sub, meas, i > 0, u, act)
        if (flags & 2) or diverged(x):
            return penalty, i + 1
        channel_errors(plant, x, cstate, ref[i], meas, err)
        running = itae_add(i, dt_ctrl, err, prev, weights, per_channel, running)
        if running > ceiling:
            return running, i + 1
    # The full run's cost is the same running sum, so pruning never changes a cost that
    # stays below its ceiling (adding non-negative terms never decreases a float sum).
    if not math.isfinite(running):
        return penalty, n
    return running, n


# One compiled entry per (plant kind, CTRL_TYPE), each with the two kinds as constants:
# ``registry.control_law`` then types and inlines only that controller's law, and LLVM
# drops the other plant's branches.  The swarm kernel flies its rows in a ``prange``
# body, where the arrays passed through the inlined steps carry no reference counting
# (a serial loop over the same body measured 352 against 214 ns per PID control period).
# With the fast-math flags of the time this took the paper-plant PID swarm from 4.5 to
# 9.2 M particle-steps/s (benchmarks/bench_tune.py, one run each); the deterministic
# flags (sim/jit.py) then cost about a quarter of it.  An entry compiles on its first
# call only (10-20 s), so a process compiles just the plant and controller it flies.
# The Python functions below choose the entry; they are the only way in.

def _make_entries(plant: int, ctrl: int) -> tuple[Callable[..., Any], ...]:
    """The kernels (closed loop, swarm ITAE) of one combination.

    Each gets its own name (``run_entry_<plant>_<ctrl>``) before numba sees it: the disk
    cache files are named after the function, and the six closures of one name shared
    an index whose numbered data files two processes could overwrite for different
    combinations, so a process could load another combination's machine code.
    """

    def run_entry(x, cstate, pp, g, cs, ref, wind, dt_ctrl, n_sub, log, stop_rule,
                  stop_arg, status):
        _run_closed_loop_body(plant, ctrl, x, cstate, pp, g, cs, ref, wind, dt_ctrl, n_sub,
                              log, stop_rule, stop_arg, status)

    def batch_entry(x0, pp, gains, cs, ref, wind, dt_ctrl, n_sub, weights, penalty,
                    ceilings, flown, per_channel):
        p = gains.shape[0]
        out = np.empty(p)
        for j in prange(p):
            c, k = _itae_run_body(plant, ctrl, x0, pp, gains[j], cs, ref, wind, dt_ctrl,
                                  n_sub, weights, penalty, ceilings[j], per_channel[j])
            out[j] = c
            flown[j] = k
        return out

    for fn in (run_entry, batch_entry):
        fn.__name__ = fn.__qualname__ = f"{fn.__name__}_{plant}_{ctrl}"
    return kernel(run_entry), kernel(parallel=True)(batch_entry)


_ENTRIES = {(p, c): _make_entries(p, c)
            for p in (PLANT_PAPER, PLANT_FULL) for c in range(len(registry.CONTROLLERS))}


def kernel_entries(plant: int, ctrl: int) -> tuple[Callable[..., Any], ...]:
    return entry_for(_ENTRIES, plant, ctrl)


def run_closed_loop(plant: int, ctrl: int, x: np.ndarray, cstate: np.ndarray,
                    pp: np.ndarray, g: np.ndarray, cs: np.ndarray, ref: np.ndarray,
                    wind: np.ndarray, dt_ctrl: float, n_sub: int, log: np.ndarray,
                    stop_rule: int, stop_arg: np.ndarray, status: np.ndarray) -> None:
    """Fly up to ``ref.shape[0]`` control periods, in place on ``x`` and ``cstate``.

    ``plant`` a plant kind (sim.layout), ``ctrl`` a ``CTRL_TYPE``; the other arguments
    as ``_run_closed_loop_body``.
    """
    kernel_entries(plant, ctrl)[0](x, cstate, pp, g, cs, ref, wind, dt_ctrl, n_sub, log,
                             stop_rule, stop_arg, status)


def itae_run(plant: int, ctrl: int, x0: np.ndarray, pp: np.ndarray, g: np.ndarray,
             cs: np.ndarray, ref: np.ndarray, wind: np.ndarray, dt_ctrl: float, n_sub: int,
             weights: np.ndarray, penalty: float, ceiling: float,
             per_channel: np.ndarray) -> tuple[float, int]:
    """(cost, control periods flown) of one gain vector (``_itae_run_body``): the swarm
    kernel with one row, so a particle's cost is the same alone or in a swarm."""
    flown = np.zeros(1, dtype=np.int64)
    per = np.zeros((1, 6))
    cost = kernel_entries(plant, ctrl)[1](x0, pp, np.ascontiguousarray(g, float).reshape(1, -1),
                                    cs, ref, wind, dt_ctrl, n_sub, weights, penalty,
                                    np.array([ceiling], float), flown, per)
    per_channel[:] = per[0]
    return float(cost[0]), int(flown[0])


def batch_itae(plant: int, ctrl: int, x0: np.ndarray, pp: np.ndarray, gains: np.ndarray,
               cs: np.ndarray, ref: np.ndarray, wind: np.ndarray, dt_ctrl: float,
               n_sub: int, weights: np.ndarray, penalty: float, ceilings: np.ndarray,
               flown: np.ndarray) -> np.ndarray:
    """Eq. 40 cost of each row of ``gains`` (P, 24), the swarm flown in parallel in the
    same ``wind`` ((n, 3) or (1, 3) m/s NED, as ``itae_run``).

    ``ceilings`` (P,): as ``itae_run``'s ``ceiling`` per row; ``flown`` (P,) int64 gets
    the control periods each row flew.
    """
    per = np.zeros((gains.shape[0], 6))
    return kernel_entries(plant, ctrl)[1](x0, pp, gains, cs, ref, wind, dt_ctrl, n_sub, weights,
                                    penalty, ceilings, flown, per)
