"""Environment: ground contact, wind with gusts.

Gusts are a first-order Gauss-Markov process per axis (time constant ``gust_tau_s``,
standard deviation ``gust_std_m_s``), sampled by the caller with its own
``numpy.random.Generator`` so runs are reproducible.
"""

from __future__ import annotations

import math

import numpy as np

from sim.jit import kernel
from sim.layout import PLANT_PAPER
from sim.params import Environment
from sim.rigid_body import euler_to_quat, quat_to_euler


@kernel
def ground_contact(kind: int, x: np.ndarray) -> bool:
    """Keep the vehicle on or above the ground (altitude >= 0, NED z <= 0).

    When the vehicle touches down while moving down it comes to rest: velocity zero,
    attitude levelled (yaw kept), rates zero.  Returns True while it rests on the ground.
    """
    if x[2] < 0.0:
        return False
    x[2] = 0.0
    if x[5] < 0.0:
        return False  # climbing away
    x[3] = 0.0
    x[4] = 0.0
    x[5] = 0.0
    if kind == PLANT_PAPER:
        x[6] = 0.0
        x[7] = 0.0
        x[9] = 0.0
        x[10] = 0.0
        x[11] = 0.0
    else:
        _, _, yaw = quat_to_euler(x[6], x[7], x[8], x[9])
        q = euler_to_quat(0.0, 0.0, yaw)
        x[6], x[7], x[8], x[9] = q[0], q[1], q[2], q[3]
        x[10] = 0.0
        x[11] = 0.0
        x[12] = 0.0
    return True


def wind_series(n: int, dt_s: float, env: Environment, rng: np.random.Generator | None,
                gust_state: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Wind velocity (n, 3) m/s NED on a grid of step ``dt_s``, and the final gust state.

    Constant wind plus Gauss-Markov gusts; with ``gust_std_m_s`` 0 or no ``rng`` the wind
    is constant.
    """
    base = np.asarray(env.wind_ned_m_s, dtype=float)
    g = np.zeros(3) if gust_state is None else np.asarray(gust_state, dtype=float).copy()
    out = np.empty((n, 3))
    if env.gust_std_m_s <= 0.0 or rng is None or n == 0:
        out[:] = base + g
        return out, g
    a = math.exp(-dt_s / env.gust_tau_s)
    b = env.gust_std_m_s * math.sqrt(1.0 - a * a)
    noise = rng.standard_normal((n, 3)) * b
    _gauss_markov(a, g, noise, out)
    out += base
    return out, out[-1] - base


@kernel
def _gauss_markov(a: float, g: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    for i in range(noise.shape[0]):
        for j in range(3):
            g[j] = a * g[j] + noise[i, j]
            out[i, j] = g[j]


def wind_from_speed(speed_m_s: float, direction_deg: float = 0.0,
                    gust_fraction: float = 0.3) -> Environment:
    """Environment with a horizontal wind blowing *from* ``direction_deg`` (0 = north).

    Gusts get a standard deviation of ``gust_fraction`` times the mean speed.
    """
    d = math.radians(direction_deg)
    wind = (-speed_m_s * math.cos(d), -speed_m_s * math.sin(d), 0.0)
    return Environment(wind_ned_m_s=wind, gust_std_m_s=gust_fraction * speed_m_s)
