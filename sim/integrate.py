"""Fixed-step RK4 for both plants, with ground contact applied after each step."""

from __future__ import annotations

import numpy as np

from sim.environment import ground_contact
from sim.jit import kernel
from sim.layout import PLANT_FULL, PLANT_PAPER
from sim.paper_model import paper_derivative
from sim.tricopter import full_derivative


@kernel(inline=True)
def derivative(kind: int, x: np.ndarray, u: np.ndarray, wind: np.ndarray, pp: np.ndarray,
               out: np.ndarray) -> None:
    """d(state)/dt of plant ``kind`` (see sim.layout)."""
    if kind == PLANT_PAPER:
        paper_derivative(x, u, wind, pp, out)
    else:
        full_derivative(x, u, wind, pp, out)


@kernel
def make_workspace(n_state: int) -> np.ndarray:
    """Scratch rows for ``rk4_step``: (5, n_state)."""
    return np.zeros((5, n_state))


@kernel
def rk4_step(kind: int, x: np.ndarray, u: np.ndarray, wind: np.ndarray, pp: np.ndarray,
             dt: float, ws: np.ndarray) -> bool:
    """Advance ``x`` in place by one RK4 step of ``dt`` s with input ``u`` held.

    ``ws`` is a workspace from ``make_workspace``.  Returns True if the vehicle rests on
    the ground after the step.
    """
    n = x.shape[0]
    k1 = ws[0, :n]
    k2 = ws[1, :n]
    k3 = ws[2, :n]
    k4 = ws[3, :n]
    tmp = ws[4, :n]
    derivative(kind, x, u, wind, pp, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    derivative(kind, tmp, u, wind, pp, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    derivative(kind, tmp, u, wind, pp, k3)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    derivative(kind, tmp, u, wind, pp, k4)
    for i in range(n):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    if kind == PLANT_FULL:
        qn = np.sqrt(x[6] ** 2 + x[7] ** 2 + x[8] ** 2 + x[9] ** 2)
        for i in range(6, 10):
            x[i] /= qn
    return ground_contact(kind, x)
