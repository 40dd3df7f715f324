"""The output predictor: the filter's estimate brought from its delayed horizon to now.

The filter runs ``lag`` control periods behind (the GPS's latency), so that a fix is
fused at the time it was taken, as EKF2 and EKF3 do.  The controllers need the state
now: the output predictor integrates every new IMU sample (with the filter's biases)
from the current output, keeps the outputs of the last ``lag`` periods in a ring, and
pulls the current output (and the ring) towards the filter by a fraction
``dt / tau`` of their difference at the delayed time each period (EKF2's
EKF2_TAU_POS/VEL complementary correction).

``nav`` rows are (position NED 0:3, velocity 3:6, quaternion 6:10), the layout of the
filter's first ten states.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.estimation.ekf import X_ABIAS, X_GBIAS, X_POS, X_QUAT, quat_mul_rotvec, strapdown
from sim.jit import kernel
from sim.sensor_models import SAMPLE_ACCEL, SAMPLE_GYRO

NAV_SIZE = 10
PREDICTOR_TAU_S = 0.25
"""Time constant of the pull towards the filter (EKF2_TAU_POS's default)."""


@kernel
def rotation_between(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """Body rotation vector (rad) taking unit quaternion ``a`` to ``b``: b = a (x) exp."""
    w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    x = a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2]
    y = a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1]
    z = a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0]
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return 2.0 * x, 2.0 * y, 2.0 * z
    k = 2.0 * math.atan2(s, w) / s
    return k * x, k * y, k * z


@kernel
def predictor_step(nav: np.ndarray, ring: np.ndarray, k: int, sample: np.ndarray,
                   x_ekf: np.ndarray, filter_running: bool, dt_s: float,
                   tau_s: float) -> None:
    """Period ``k``: integrate ``sample``'s IMU into ``nav`` and remember it in ``ring``
    (``lag`` rows); if ``filter_running``, ``x_ekf`` is the filter at period
    ``k - lag``, which the output of that period (the ring's oldest row) is pulled to:
    position and velocity of the output and of the whole ring, attitude of the output
    only (EKF2 does the same)."""
    lag = ring.shape[0]
    strapdown(nav, sample[SAMPLE_GYRO] - x_ekf[X_GBIAS],
              sample[SAMPLE_GYRO + 1] - x_ekf[X_GBIAS + 1],
              sample[SAMPLE_GYRO + 2] - x_ekf[X_GBIAS + 2],
              sample[SAMPLE_ACCEL] - x_ekf[X_ABIAS],
              sample[SAMPLE_ACCEL + 1] - x_ekf[X_ABIAS + 1],
              sample[SAMPLE_ACCEL + 2] - x_ekf[X_ABIAS + 2], dt_s)
    slot = k % lag
    if filter_running:
        gain = min(1.0, dt_s / tau_s)
        old = ring[slot]
        dp = np.empty(6)
        for i in range(6):
            dp[i] = gain * (x_ekf[X_POS + i] - old[X_POS + i])
        rx, ry, rz = rotation_between(old[X_QUAT:X_QUAT + 4], x_ekf[X_QUAT:X_QUAT + 4])
        rx, ry, rz = gain * rx, gain * ry, gain * rz
        for j in range(lag):          # position and velocity: the whole ring (as EKF2)
            if j == slot:
                continue
            for i in range(6):
                ring[j, X_POS + i] += dp[i]
        for i in range(6):
            nav[X_POS + i] += dp[i]
        quat_mul_rotvec(nav[X_QUAT:X_QUAT + 4], rx, ry, rz)
    for i in range(NAV_SIZE):
        ring[slot, i] = nav[i]
