"""Fixed-step RK4 for both plants, with ground contact applied after each step.

One body (``_rk4``), compiled into three entries:

- ``rk4_step_paper`` and ``rk4_step_full``: one plant each, the plant kind a constant
  inside, no kind argument.  The closed loop calls these (by a constant branch on its
  plant kind).  Each is its own numba dispatcher with one signature, so nothing another
  caller compiles can be picked for it: with one dispatcher taking the kind, a build
  first compiled from a plain Python call with an integer kind (as the plant tests
  make) was later chosen by the kernels too, instead of the build specialised on the
  constant kind, and the tuner's rate depended on what compiled first.
- ``rk4_step(kind, ...)``: the generic entry for Python callers and tests; the kind is
  a run-time value.  It gives the same numbers (``tests/test_kernel_entries.py``).

The stages are scalars, not rows of a workspace array: the paper plant's derivative is
a copy of the state but for six accelerations (``sim.paper_model.paper_accelerations``)
and the full plant's is 14 slopes (``sim.tricopter.full_rates``); the position never
enters either, so its stage slopes are the stages' velocities.  With the stages in
registers (the compiler had to assume a workspace row may alias the state, and reload
it after every store) the paper-plant PID swarm went from 7.0 to 11.8 M
particle-steps/s and the full-plant one from 3.5 to 4.1 M (``benchmarks/bench_tune.py``),
with the same arithmetic in the same order, so every flight gives the same bits as
before (``tests/test_plant.py`` checks each step against the textbook four-stage
formula).

The ground contact is a private inlined copy of ``sim.environment.ground_contact`` for
the same reason (that kernel takes the kind and is also called from Python).
"""

from __future__ import annotations

import numpy as np

from sim.environment import ground_contact
from sim.jit import kernel
from sim.layout import PLANT_FULL, PLANT_PAPER
from sim.paper_model import paper_accelerations
from sim.tricopter import full_rates, full_state_tail

# Inlined at numba's IR level into each entry, so the constant kind prunes the branches.
_ground_contact = kernel(inline=True)(ground_contact.py_func)


@kernel(inline=True)
def _rk4_paper(x: np.ndarray, u: np.ndarray, wind: np.ndarray, pp: np.ndarray,
               dt: float) -> None:
    """The paper plant's RK4 step with its stages in scalars (no workspace)."""
    h = 0.5 * dt
    v0, v1, v2 = x[3], x[4], x[5]
    a0, a1 = x[6], x[7]  # roll, pitch (yaw never enters eqs. 4-9)
    r0, r1, r2 = x[9], x[10], x[11]
    # k1 (positions dot = v, angles dot = r)
    p1 = paper_accelerations(a0, a1, v0, v1, v2, r0, r1, r2, u, wind, pp)
    sv0, sv1, sv2 = v0 + h * p1[0], v1 + h * p1[1], v2 + h * p1[2]
    sa0, sa1 = a0 + h * r0, a1 + h * r1
    sr0, sr1, sr2 = r0 + h * p1[3], r1 + h * p1[4], r2 + h * p1[5]
    k2v0, k2v1, k2v2, k2r0, k2r1, k2r2 = sv0, sv1, sv2, sr0, sr1, sr2
    p2 = paper_accelerations(sa0, sa1, sv0, sv1, sv2, sr0, sr1, sr2, u, wind, pp)
    sv0, sv1, sv2 = v0 + h * p2[0], v1 + h * p2[1], v2 + h * p2[2]
    sa0, sa1 = a0 + h * k2r0, a1 + h * k2r1
    sr0, sr1, sr2 = r0 + h * p2[3], r1 + h * p2[4], r2 + h * p2[5]
    k3v0, k3v1, k3v2, k3r0, k3r1, k3r2 = sv0, sv1, sv2, sr0, sr1, sr2
    p3 = paper_accelerations(sa0, sa1, sv0, sv1, sv2, sr0, sr1, sr2, u, wind, pp)
    sv0, sv1, sv2 = v0 + dt * p3[0], v1 + dt * p3[1], v2 + dt * p3[2]
    sa0, sa1 = a0 + dt * k3r0, a1 + dt * k3r1
    sr0, sr1, sr2 = r0 + dt * p3[3], r1 + dt * p3[4], r2 + dt * p3[5]
    p4 = paper_accelerations(sa0, sa1, sv0, sv1, sv2, sr0, sr1, sr2, u, wind, pp)
    c = dt / 6.0
    x[0] += c * (v0 + 2.0 * k2v0 + 2.0 * k3v0 + sv0)
    x[1] += c * (v1 + 2.0 * k2v1 + 2.0 * k3v1 + sv1)
    x[2] += c * (v2 + 2.0 * k2v2 + 2.0 * k3v2 + sv2)
    x[3] += c * (p1[0] + 2.0 * p2[0] + 2.0 * p3[0] + p4[0])
    x[4] += c * (p1[1] + 2.0 * p2[1] + 2.0 * p3[1] + p4[1])
    x[5] += c * (p1[2] + 2.0 * p2[2] + 2.0 * p3[2] + p4[2])
    x[6] += c * (r0 + 2.0 * k2r0 + 2.0 * k3r0 + sr0)
    x[7] += c * (r1 + 2.0 * k2r1 + 2.0 * k3r1 + sr1)
    x[8] += c * (r2 + 2.0 * k2r2 + 2.0 * k3r2 + sr2)
    x[9] += c * (p1[3] + 2.0 * p2[3] + 2.0 * p3[3] + p4[3])
    x[10] += c * (p1[4] + 2.0 * p2[4] + 2.0 * p3[4] + p4[4])
    x[11] += c * (p1[5] + 2.0 * p2[5] + 2.0 * p3[5] + p4[5])


@kernel(inline=True)
def _stage14(s: tuple, h: float, k: tuple) -> tuple:
    """s + h*k for the 14 non-position slots of a full-plant state."""
    return (s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3],
            s[4] + h * k[4], s[5] + h * k[5], s[6] + h * k[6], s[7] + h * k[7],
            s[8] + h * k[8], s[9] + h * k[9], s[10] + h * k[10], s[11] + h * k[11],
            s[12] + h * k[12], s[13] + h * k[13])


@kernel(inline=True)
def _rk4_full(x: np.ndarray, u: np.ndarray, wind: np.ndarray, pp: np.ndarray,
              dt: float) -> None:
    """The full plant's RK4 step with its stages in scalars; quaternion renormed.

    The position never enters the derivative: its stage slopes are the stages'
    velocities (slots 0..2 of each stage).
    """
    h = 0.5 * dt
    s1 = full_state_tail(x)
    k1 = full_rates(s1, u, wind, pp)
    s2 = _stage14(s1, h, k1)
    k2 = full_rates(s2, u, wind, pp)
    s3 = _stage14(s1, h, k2)
    k3 = full_rates(s3, u, wind, pp)
    s4 = _stage14(s1, dt, k3)
    k4 = full_rates(s4, u, wind, pp)
    c = dt / 6.0
    for i in range(3):
        x[i] += c * (s1[i] + 2.0 * s2[i] + 2.0 * s3[i] + s4[i])
    for i in range(14):
        x[3 + i] += c * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    qn = np.sqrt(x[6] ** 2 + x[7] ** 2 + x[8] ** 2 + x[9] ** 2)
    for i in range(6, 10):
        x[i] /= qn


@kernel(inline=True)
def _rk4(kind: int, x: np.ndarray, u: np.ndarray, wind: np.ndarray, pp: np.ndarray,
         dt: float) -> bool:
    """The RK4 step of plant ``kind`` (the body of every entry; see ``rk4_step``)."""
    if kind == PLANT_PAPER:
        _rk4_paper(x, u, wind, pp, dt)
    else:
        _rk4_full(x, u, wind, pp, dt)
    return _ground_contact(kind, x)


@kernel
def rk4_step_paper(x: np.ndarray, u: np.ndarray, wind: np.ndarray, pp: np.ndarray,
                   dt: float) -> bool:
    """``rk4_step`` of the paper plant (12 states, input U1..U4), compiled on its own."""
    return _rk4(PLANT_PAPER, x, u, wind, pp, dt)


@kernel
def rk4_step_full(x: np.ndarray, u: np.ndarray, wind: np.ndarray, pp: np.ndarray,
                  dt: float) -> bool:
    """``rk4_step`` of the full plant (17 states, rotor-speed and tilt commands)."""
    return _rk4(PLANT_FULL, x, u, wind, pp, dt)


@kernel
def rk4_step(kind: int, x: np.ndarray, u: np.ndarray, wind: np.ndarray, pp: np.ndarray,
             dt: float) -> bool:
    """Advance ``x`` in place by one RK4 step of ``dt`` s with input ``u`` held.

    ``kind`` a plant kind (sim.layout).  Returns True if the vehicle rests on the
    ground after the step.  The generic entry for Python callers: kernels call
    ``rk4_step_paper`` / ``rk4_step_full``.
    """
    return _rk4(kind, x, u, wind, pp, dt)
