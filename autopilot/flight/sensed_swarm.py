"""The tuner's swarm kernel on estimates: ``closed_loop.batch_itae`` with realistic sensing.

Every row (a gain vector) flies the experiment from the same start: the same true state,
the same sensors (their turn-on biases), the same filter start and the same draws of
sensor noise, so two rows differ by their gains alone (common random numbers: PSO
compares particles on the same noise).  The control law flies on the estimate
(``sensed_loop.sensed_period``, the one the offline flights and the vehicle fly); the
cost is eq. 40 on the true errors, as with ideal sensing (``closed_loop.channel_errors``
and ``closed_loop.itae_add``), with the same ceiling rule and penalty.

``SensedStart`` holds that start (the arrays of a ``flight.sensing.SensingState`` just
after ``start``, and the noise draws of the whole experiment); it pickles, so it travels
with a ``tuning.step_tests.StepExperiment`` to Dask workers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numba import prange

from autopilot.control import registry
from autopilot.control.layout import CTRL_STATE_SIZE, MEAS_SIZE
from autopilot.flight.closed_loop import channel_errors, diverged, itae_add
from autopilot.flight.entry_table import entry_for
from autopilot.flight.sensed_loop import SCRATCH_SIZE, sensed_period
from autopilot.flight.sensing import SensingState
from sim.jit import kernel
from sim.layout import PLANT_FULL, PLANT_PAPER
from sim.rigid_body import euler_to_quat
from sim.sensor_params import SensorParams


@dataclass
class SensedStart:
    """The sensing arrays at an experiment's start and its (n, NORMALS_PER_STEP) draws;
    field names as ``SensingState``'s, so ``copy()`` can stand in for one."""

    sensing: str
    sp: np.ndarray
    ep: np.ndarray
    earth: np.ndarray
    sstate: np.ndarray
    samples: np.ndarray
    ekf_x: np.ndarray
    ekf_P: np.ndarray
    nav: np.ndarray
    nav_ring: np.ndarray
    prev: np.ndarray
    counters: np.ndarray
    ratios: np.ndarray
    fused: np.ndarray
    normals: np.ndarray

    def copy(self) -> SensedStart:
        """A copy whose arrays a flight may change."""
        return SensedStart(**{f.name: (getattr(self, f.name).copy() if f.name != "sensing"
                                       else self.sensing) for f in fields(self)})


def sensed_start(sensors: SensorParams, name: str, seed: int, plant_kind: int,
                 x0: np.ndarray, dt_s: float, periods: int) -> SensedStart:
    """The start of a sensed experiment from true state ``x0``: sensors and noise drawn
    from ``numpy.random.default_rng(seed)``, the filter matched to the sensors."""
    state = SensingState.create(sensors, np.random.default_rng(seed), dt_s)
    if plant_kind == PLANT_PAPER:
        q = np.array(euler_to_quat(float(x0[6]), float(x0[7]), float(x0[8])))
    else:
        q = np.asarray(x0[6:10], float)
    state.start(x0[0:3], x0[3:6], q)
    normals = state.normals(periods)
    return SensedStart(name, *(getattr(state, f.name).copy() for f in fields(SensedStart)
                               if f.name not in ("sensing", "normals")),
                       normals=np.ascontiguousarray(normals))


@kernel(inline=True)
def _sensed_itae_body(plant: int, ctrl: int, x0: np.ndarray, pp: np.ndarray,
                      g: np.ndarray, cs: np.ndarray, ref: np.ndarray, wind: np.ndarray,
                      dt_ctrl: float, n_sub: int, weights: np.ndarray, penalty: float,
                      ceiling: float, per_channel: np.ndarray, sp: np.ndarray,
                      ep: np.ndarray, earth: np.ndarray, sstate0: np.ndarray,
                      normals: np.ndarray, samples0: np.ndarray, ekf_x0: np.ndarray,
                      ekf_P0: np.ndarray, nav0: np.ndarray, nav_ring0: np.ndarray,
                      prev0: np.ndarray, counters0: np.ndarray) -> tuple[float, int]:
    """``closed_loop._itae_run_body`` flown on estimates from the sensing start (module
    docstring); the filter's test ratios and fusion counts start at zero."""
    x = x0.copy()
    sstate = sstate0.copy()
    samples = samples0.copy()
    ekf_x = ekf_x0.copy()
    ekf_P = ekf_P0.copy()
    nav = nav0.copy()
    nav_ring = nav_ring0.copy()
    prev = prev0.copy()
    counters = counters0.copy()
    ratios = np.zeros(4)
    fused = np.zeros(3, dtype=np.int64)
    cstate = np.zeros(CTRL_STATE_SIZE)
    meas = np.zeros(MEAS_SIZE)
    truth = np.zeros(MEAS_SIZE)
    u = np.zeros(4)
    act = np.zeros(4)
    scratch = np.zeros(SCRATCH_SIZE)
    err = np.zeros(6)
    prev_err = np.zeros(6)
    n = ref.shape[0]
    wind_step = 1 if wind.shape[0] >= n else 0
    for k in range(6):
        per_channel[k] = 0.0
    running = 0.0
    for i in range(n):
        flags = sensed_period(plant, ctrl, x, cstate, pp, g, cs, ref[i], wind[i * wind_step],
                              dt_ctrl, n_sub, sp, ep, earth, sstate, normals[i], samples,
                              ekf_x, ekf_P, nav, nav_ring, prev, counters, ratios, fused,
                              meas, u, act, scratch)
        if (flags & 2) or diverged(x):
            return penalty, i + 1
        channel_errors(plant, x, cstate, ref[i], truth, err)
        running = itae_add(i, dt_ctrl, err, prev_err, weights, per_channel, running)
        if running > ceiling:
            return running, i + 1
    if not math.isfinite(running):
        return penalty, n
    return running, n


def _make_entry(plant: int, ctrl: int) -> Callable[..., Any]:
    """The sensed swarm kernel of one combination, named for its disk cache."""

    def sensed_batch_entry(x0, pp, gains, cs, ref, wind, dt_ctrl, n_sub, weights, penalty,
                           ceilings, flown, per_channel, sp, ep, earth, sstate, normals,
                           samples, ekf_x, ekf_P, nav, nav_ring, prev, counters):
        p = gains.shape[0]
        out = np.empty(p)
        for j in prange(p):
            c, k = _sensed_itae_body(plant, ctrl, x0, pp, gains[j], cs, ref, wind, dt_ctrl,
                                     n_sub, weights, penalty, ceilings[j], per_channel[j],
                                     sp, ep, earth, sstate, normals, samples, ekf_x, ekf_P,
                                     nav, nav_ring, prev, counters)
            out[j] = c
            flown[j] = k
        return out

    sensed_batch_entry.__name__ = sensed_batch_entry.__qualname__ = \
        f"sensed_batch_entry_{plant}_{ctrl}"
    return kernel(parallel=True)(sensed_batch_entry)


_ENTRIES = {(p, c): _make_entry(p, c)
            for p in (PLANT_PAPER, PLANT_FULL) for c in range(len(registry.CONTROLLERS))}


def sensed_batch_entry(plant: int, ctrl: int) -> Callable[..., Any]:
    """The compiled-on-demand sensed swarm kernel of one plant kind and CTRL_TYPE."""
    return entry_for(_ENTRIES, plant, ctrl)


def batch_sensed_itae(plant: int, ctrl: int, x0: np.ndarray, pp: np.ndarray,
                      gains: np.ndarray, cs: np.ndarray, ref: np.ndarray, wind: np.ndarray,
                      dt_ctrl: float, n_sub: int, weights: np.ndarray, penalty: float,
                      ceilings: np.ndarray, flown: np.ndarray, start: SensedStart,
                      per_channel: np.ndarray | None = None) -> np.ndarray:
    """``closed_loop.batch_itae`` on estimates from ``start`` (its ``normals`` at least
    ``ref.shape[0]`` rows); ``per_channel`` (P, 6), if given, gets each row's channels."""
    if start.normals.shape[0] < ref.shape[0]:
        raise ValueError(f"the sensing start has draws for {start.normals.shape[0]} "
                         f"periods, the experiment flies {ref.shape[0]}")
    per = np.zeros((gains.shape[0], 6)) if per_channel is None else per_channel
    s = start
    return sensed_batch_entry(plant, ctrl)(
        x0, pp, gains, cs, ref, wind, dt_ctrl, n_sub, weights, penalty, ceilings, flown,
        per, s.sp, s.ep, s.earth, s.sstate, s.normals, s.samples, s.ekf_x, s.ekf_P, s.nav,
        s.nav_ring, s.prev, s.counters)
