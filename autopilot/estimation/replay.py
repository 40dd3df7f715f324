"""Sensors and filter over a recorded flight: the truth a flight log holds, sensed and
estimated step by step (plain Python around the kernels; for tests and analysis).

``truth_from_log`` recovers per control period the attitude at its start, the mean body
rate (the delta angle over the period) and the mean acceleration (the change of
velocity); ``sense`` samples them with the sensor models; ``replay_filter`` runs the
filter over the samples, starting from a given state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.estimation.ekf import D_SIZE, X_SIZE, ekf_init
from autopilot.estimation.ekf_step import ekf_step
from autopilot.estimation.output_predictor import rotation_between
from sim.rigid_body import euler_to_quat
from sim.sensor_models import (
    NORMALS_PER_STEP,
    SAMPLE_SIZE,
    earth_field_ned,
    initial_sensor_state,
    sensor_step,
)


@dataclass(frozen=True)
class Truth:
    """Per control period k (n rows): position and velocity at its end (NED), attitude
    at its start and end (w, x, y, z), mean body rate rad/s, mean acceleration m/s^2."""

    pos: np.ndarray
    vel: np.ndarray
    q_start: np.ndarray
    q_end: np.ndarray
    omega_b: np.ndarray
    accel_ned: np.ndarray
    dt_s: float


def truth_from_log(pos: np.ndarray, vel: np.ndarray, euler: np.ndarray,
                   dt_s: float) -> Truth:
    """Truth per period from samples at t0, t1, ... (pos, vel NED; euler ZYX rad): row k
    of the result is the period from sample k to sample k + 1."""
    q = np.array([euler_to_quat(*e) for e in euler])
    for k in range(1, len(q)):                 # one hemisphere, for the deltas
        if q[k] @ q[k - 1] < 0:
            q[k] = -q[k]
    omega = np.array([rotation_between(q[k], q[k + 1]) for k in range(len(q) - 1)]) / dt_s
    accel = np.diff(vel, axis=0) / dt_s
    return Truth(pos[1:], vel[1:], q[:-1], q[1:], omega, accel, dt_s)


def sense(truth: Truth, sp: np.ndarray, rng: np.random.Generator,
          gps_every: int) -> np.ndarray:
    """Sample rows (n, SAMPLE_SIZE) of the truth; a GPS fix every ``gps_every`` periods
    (no vibration: the truth holds no thrust)."""
    n = truth.pos.shape[0]
    state = initial_sensor_state(sp, rng)
    z = rng.standard_normal((n, NORMALS_PER_STEP))
    out = np.zeros((n, SAMPLE_SIZE))
    for k in range(n):
        sensor_step(state, truth.q_start[k], truth.q_end[k], truth.omega_b[k],
                    truth.pos[k], truth.vel[k], truth.accel_ned[k], z[k], sp, truth.dt_s,
                    (k + 1) % gps_every == 0, 0.0, out[k])
    return out


@dataclass(frozen=True)
class Replay:
    """The filter's nominal state (n, X_SIZE) and covariance (n, D_SIZE, D_SIZE) after
    each period, its last test ratios and the fused counts (GPS, baro, heading)."""

    x: np.ndarray
    P: np.ndarray
    ratios: np.ndarray
    fused: np.ndarray


def replay_filter(samples: np.ndarray, pos0: np.ndarray, vel0: np.ndarray,
                  q0: np.ndarray, ep: np.ndarray, sp: np.ndarray, dt_s: float) -> Replay:
    """Run the filter over ``samples`` from the given start (its initial spreads)."""
    x = np.zeros(X_SIZE)
    P = np.zeros((D_SIZE, D_SIZE))
    ekf_init(x, P, np.asarray(pos0, float), np.asarray(vel0, float),
             np.asarray(q0, float), ep)
    n = samples.shape[0]
    xs, Ps = np.zeros((n, X_SIZE)), np.zeros((n, D_SIZE, D_SIZE))
    ratios, fused = np.zeros(4), np.zeros(3, dtype=np.int64)
    earth = np.array(earth_field_ned(sp))
    for k in range(n):
        ekf_step(x, P, samples[k], k + 1, dt_s, ep, earth, ratios, fused)
        xs[k], Ps[k] = x, P
    return Replay(xs, Ps, ratios, fused)
