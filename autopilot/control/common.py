"""Pieces both control laws share: heading-frame rotation, tilt limits, saturation."""

from __future__ import annotations

import math

import numpy as np

from autopilot.control.layout import C_G, C_MASS, C_TILT_MAX, C_U1_MAX
from sim.jit import kernel


@kernel
def clamp(v: float, lo: float, hi: float) -> float:
    """``v`` limited to [lo, hi]."""
    return min(max(v, lo), hi)


@kernel
def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi) rad (returned unchanged when already inside)."""
    if -math.pi <= a < math.pi:
        return a
    two_pi = 2.0 * math.pi
    w = a - two_pi * math.floor((a + math.pi) / two_pi)
    return w if w < math.pi else w - two_pi


@kernel
def sat(s: float) -> float:
    """Eq. 29 corrected: sign(s) for |s| > 1, s otherwise."""
    if s > 1.0:
        return 1.0
    if s < -1.0:
        return -1.0
    return s


@kernel(inline=True)
def thrust_from_accel(a_up: float, roll: float, pitch: float, cs: np.ndarray) -> float:
    """U1 (N) giving vertical acceleration ``a_up`` (m/s^2) at the present tilt, limited."""
    c = math.cos(roll) * math.cos(pitch)
    if c < 0.5:
        c = 0.5
    return clamp(cs[C_MASS] * (a_up + cs[C_G]) / c, 0.0, cs[C_U1_MAX])


@kernel(inline=True)
def tilt_from_accel(ax: float, ay: float, yaw: float, u1: float, linear: bool,
                    cs: np.ndarray) -> tuple[float, float]:
    """Commanded (roll, pitch) in rad for horizontal acceleration (ax north, ay east).

    The command is rotated into the heading frame (DESIGN.md section 4), so non-zero
    yaw works; at yaw 0 it is eqs. 15-16 (``linear``) or the IBSM arcsine form.
    """
    m = cs[C_MASS]
    lim = cs[C_TILT_MAX]
    u = max(u1, 0.1 * m * cs[C_G])
    cy, sy = math.cos(yaw), math.sin(yaw)
    a_fwd = cy * ax + sy * ay
    a_right = -sy * ax + cy * ay
    if linear:
        pitch = clamp(-m * a_fwd / u, -lim, lim)
        roll = clamp(m * a_right / u, -lim, lim)
    else:
        pitch = math.asin(clamp(-m * a_fwd / u, -math.sin(lim), math.sin(lim)))
        roll = math.asin(clamp(m * a_right / (u * math.cos(pitch)), -math.sin(lim),
                               math.sin(lim)))
    return roll, pitch
