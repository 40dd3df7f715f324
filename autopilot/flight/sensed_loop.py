"""The closed loop flown on estimates: sensors sample the plant, the filter estimates its
state, the controllers fly on the estimate.

``run_sensed_loop`` is ``closed_loop.run_closed_loop`` with realistic sensing: each
control period the control law reads the output predictor's state (position, velocity,
attitude; Euler rates from the gyro less the filter's bias), then the plant steps, the
sensor models sample the period (``sim.sensor_models``), the filter processes the
sample of ``lag`` periods ago (``autopilot.estimation.ekf_step``: the GPS's latency, so
each fix is fused at the time it was taken) and the output predictor brings it to now
(``autopilot.estimation.output_predictor``).  The log is the truth, as in the ideal
loop; ``est_log`` gets the output predictor's state per period.

The sensing arrays live in a ``SensingState`` (``flight.sensing``) that the caller keeps
between chunks, so a flight in many chunks is the flight in one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from autopilot.control import registry
from autopilot.control.layout import C_G, C_MASS, MEAS_SIZE
from autopilot.estimation.ekf import X_GBIAS
from autopilot.estimation.ekf_step import ekf_step
from autopilot.estimation.output_predictor import (
    PREDICTOR_TAU_S,
    predictor_step,
    rotation_between,
)
from autopilot.flight.closed_loop import (
    REASON_END,
    closed_loop_step,
    log_row,
    stop_after,
)
from autopilot.flight.entry_table import entry_for
from sim.jit import kernel
from sim.layout import PLANT_FULL, PLANT_PAPER
from sim.rigid_body import body_rates_to_euler_rates, euler_to_quat, quat_rotate, quat_to_euler
from sim.sensor_models import GRAVITY_M_S2, SAMPLE_GYRO, sensor_step

# counters (int64): periods flown since the start, GPS period in control periods, lag,
# the filter's period of its last fused GPS fix (-1: none yet)
K_STEP, K_GPS_EVERY, K_LAG, K_LAST_GPS = 0, 1, 2, 3
COUNTERS_SIZE = 4
PREV_SIZE = 10
"""``prev``: the true attitude quaternion (0:4) and velocity (4:7) at the end of the last
period, and its true specific force in body axes (7:10, m/s/s)."""
SCRATCH_SIZE = 10


@kernel(inline=True)
def true_attitude(plant: int, x: np.ndarray, q: np.ndarray) -> None:
    """The plant's attitude as a unit quaternion (w, x, y, z; body FRD to NED)."""
    if plant == PLANT_PAPER:
        q[0], q[1], q[2], q[3] = euler_to_quat(x[6], x[7], x[8])
        return
    for i in range(4):
        q[i] = x[6 + i]


@kernel(inline=True)
def estimated_measurement(nav: np.ndarray, gyro: np.ndarray, ekf_x: np.ndarray,
                          meas: np.ndarray) -> None:
    """The controllers' 12-vector (pos, vel, euler, euler rates) from the estimate."""
    for i in range(6):
        meas[i] = nav[i]
    roll, pitch, yaw = quat_to_euler(nav[6], nav[7], nav[8], nav[9])
    meas[6], meas[7], meas[8] = roll, pitch, yaw
    rd, pd, yd = body_rates_to_euler_rates(roll, pitch, gyro[0] - ekf_x[X_GBIAS],
                                           gyro[1] - ekf_x[X_GBIAS + 1],
                                           gyro[2] - ekf_x[X_GBIAS + 2])
    meas[9], meas[10], meas[11] = rd, pd, yd


@kernel(inline=True)
def sensed_period(plant: int, ctrl: int, x: np.ndarray, cstate: np.ndarray,
                  pp: np.ndarray, g: np.ndarray, cs: np.ndarray, ref_row: np.ndarray,
                  wind_row: np.ndarray, dt_ctrl: float, n_sub: int, sp: np.ndarray,
                  ep: np.ndarray, earth: np.ndarray, sstate: np.ndarray,
                  normals_row: np.ndarray, samples: np.ndarray, ekf_x: np.ndarray,
                  ekf_P: np.ndarray, nav: np.ndarray, nav_ring: np.ndarray,
                  prev: np.ndarray, counters: np.ndarray, ratios: np.ndarray,
                  fused: np.ndarray, meas: np.ndarray, u: np.ndarray, act: np.ndarray,
                  scratch: np.ndarray) -> int:
    """One control period on estimates (module docstring): control on the estimate, the
    plant, the sensors, the filter at the delayed horizon, the output predictor.  Returns
    ``closed_loop_step``'s flags; ``meas`` gets the estimate the control law read;
    ``scratch`` (``SCRATCH_SIZE``) is work space."""
    q_end = scratch[0:4]
    omega = scratch[4:7]
    accel = scratch[7:10]
    ring = samples.shape[0]
    lag = counters[K_LAG]
    k = counters[K_STEP]
    latest = samples[(k - 1) % ring] if k > 0 else samples[0]
    estimated_measurement(nav, latest[SAMPLE_GYRO:SAMPLE_GYRO + 3], ekf_x, meas)
    flags = closed_loop_step(plant, ctrl, x, cstate, pp, g, cs, ref_row, wind_row, dt_ctrl,
                             n_sub, meas, True, u, act)
    # the sensors sample the period just flown
    true_attitude(plant, x, q_end)
    rx, ry, rz = rotation_between(prev[0:4], q_end)
    omega[0], omega[1], omega[2] = rx / dt_ctrl, ry / dt_ctrl, rz / dt_ctrl
    for j in range(3):
        accel[j] = (x[3 + j] - prev[4 + j]) / dt_ctrl
    fx, fy, fz = quat_rotate(prev[0], -prev[1], -prev[2], -prev[3], accel[0], accel[1],
                             accel[2] - GRAVITY_M_S2)
    prev[7], prev[8], prev[9] = fx, fy, fz
    row = samples[k % ring]
    thrust_ratio = u[0] / (cs[C_MASS] * cs[C_G])   # the period's U1 over the hover thrust
    sensor_step(sstate, prev[0:4], q_end, omega, x[0:3], x[3:6], accel, normals_row, sp,
                dt_ctrl, (k + 1) % counters[K_GPS_EVERY] == 0, thrust_ratio, row)
    for j in range(4):
        prev[j] = q_end[j]
    for j in range(3):
        prev[4 + j] = x[3 + j]
    running = k >= lag
    if running:
        before = fused[0]
        ekf_step(ekf_x, ekf_P, samples[(k - lag) % ring], k - lag + 1, dt_ctrl, ep,
                 earth, ratios, fused)
        if fused[0] > before:
            counters[K_LAST_GPS] = k - lag
    predictor_step(nav, nav_ring, k, row, ekf_x, running, dt_ctrl, PREDICTOR_TAU_S)
    counters[K_STEP] = k + 1
    return flags


@kernel(inline=True)
def _run_sensed_body(plant: int, ctrl: int, x: np.ndarray, cstate: np.ndarray,
                     pp: np.ndarray, g: np.ndarray, cs: np.ndarray, ref: np.ndarray,
                     wind: np.ndarray, dt_ctrl: float, n_sub: int, log: np.ndarray,
                     stop_rule: int, stop_arg: np.ndarray, status: np.ndarray,
                     sp: np.ndarray, ep: np.ndarray, earth: np.ndarray, sstate: np.ndarray,
                     normals: np.ndarray, samples: np.ndarray, ekf_x: np.ndarray,
                     ekf_P: np.ndarray, nav: np.ndarray, nav_ring: np.ndarray,
                     prev: np.ndarray, counters: np.ndarray, ratios: np.ndarray,
                     fused: np.ndarray, est_log: np.ndarray) -> None:
    """``closed_loop._run_closed_loop_body`` on estimates (``sensed_period`` per period).
    ``prev`` (``PREV_SIZE``): the truth at the end of the last period."""
    n = ref.shape[0]
    meas = np.zeros(MEAS_SIZE)
    u = np.zeros(4)
    act = np.zeros(4)
    scratch = np.zeros(SCRATCH_SIZE)
    do_log = log.shape[0] >= n
    do_est = est_log.shape[0] >= n
    wind_step = 1 if wind.shape[0] >= n else 0
    rest_time = stop_arg[2] if stop_arg.shape[0] > 2 else 0.0
    hover = cs[C_MASS] * cs[C_G]
    status[1] = REASON_END
    bad = 0
    i = 0
    while i < n:
        flags = sensed_period(plant, ctrl, x, cstate, pp, g, cs, ref[i], wind[i * wind_step],
                              dt_ctrl, n_sub, sp, ep, earth, sstate, normals[i], samples,
                              ekf_x, ekf_P, nav, nav_ring, prev, counters, ratios, fused,
                              meas, u, act, scratch)
        if flags & 2:
            bad += 1
        if do_log:
            log_row(plant, x, meas, u, act, cstate, flags, log[i])
        if do_est:
            for j in range(nav.shape[0]):
                est_log[i, j] = nav[j]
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


def _make_entry(plant: int, ctrl: int) -> Callable[..., Any]:
    """The sensed closed-loop kernel of one combination, named for its disk cache as
    ``closed_loop``'s entries are."""

    def sensed_entry(x, cstate, pp, g, cs, ref, wind, dt_ctrl, n_sub, log, stop_rule,
                     stop_arg, status, sp, ep, earth, sstate, normals, samples, ekf_x,
                     ekf_P, nav, nav_ring, prev, counters, ratios, fused, est_log):
        _run_sensed_body(plant, ctrl, x, cstate, pp, g, cs, ref, wind, dt_ctrl, n_sub, log,
                         stop_rule, stop_arg, status, sp, ep, earth, sstate, normals,
                         samples, ekf_x, ekf_P, nav, nav_ring, prev, counters, ratios,
                         fused, est_log)

    sensed_entry.__name__ = sensed_entry.__qualname__ = f"sensed_entry_{plant}_{ctrl}"
    return kernel(sensed_entry)


_ENTRIES = {(p, c): _make_entry(p, c)
            for p in (PLANT_PAPER, PLANT_FULL) for c in range(len(registry.CONTROLLERS))}


def sensed_run_entry(plant: int, ctrl: int) -> Callable[..., Any]:
    """The compiled-on-demand sensed closed loop of one plant kind and CTRL_TYPE."""
    return entry_for(_ENTRIES, plant, ctrl)


def run_sensed_loop(plant: int, ctrl: int, x: np.ndarray, cstate: np.ndarray,
                    pp: np.ndarray, g: np.ndarray, cs: np.ndarray, ref: np.ndarray,
                    wind: np.ndarray, dt_ctrl: float, n_sub: int, log: np.ndarray,
                    stop_rule: int, stop_arg: np.ndarray, status: np.ndarray,
                    sensing: Any, normals: np.ndarray, est_log: np.ndarray) -> None:
    """Fly up to ``ref.shape[0]`` periods on estimates; ``sensing`` a
    ``flight.sensing.SensingState``, ``normals`` (n, NORMALS_PER_STEP) standard normals,
    ``est_log`` (n, 10) or (0, 10).  Other arguments as ``run_closed_loop``."""
    entry = sensed_run_entry(plant, ctrl)
    s = sensing
    entry(x, cstate, pp, g, cs, ref, wind, dt_ctrl, n_sub, log, stop_rule, stop_arg, status,
          s.sp, s.ep, s.earth, s.sstate, normals, s.samples, s.ekf_x, s.ekf_P, s.nav,
          s.nav_ring, s.prev, s.counters, s.ratios, s.fused, est_log)
