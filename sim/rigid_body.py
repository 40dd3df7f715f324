"""Rigid-body kinematics helpers: quaternions (w, x, y, z; body FRD to NED) and Euler angles."""

from __future__ import annotations

import math

import numpy as np

from sim.jit import kernel
from sim.trig import sin_cos


@kernel
def quat_rotate(q0: float, q1: float, q2: float, q3: float, x: float, y: float,
                z: float) -> tuple[float, float, float]:
    """Body vector (x, y, z) rotated into NED by unit quaternion q."""
    return ((1 - 2 * (q2 * q2 + q3 * q3)) * x + 2 * (q1 * q2 - q0 * q3) * y
            + 2 * (q1 * q3 + q0 * q2) * z,
            2 * (q1 * q2 + q0 * q3) * x + (1 - 2 * (q1 * q1 + q3 * q3)) * y
            + 2 * (q2 * q3 - q0 * q1) * z,
            2 * (q1 * q3 - q0 * q2) * x + 2 * (q2 * q3 + q0 * q1) * y
            + (1 - 2 * (q1 * q1 + q2 * q2)) * z)


@kernel
def quat_to_euler(q0: float, q1: float, q2: float, q3: float) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw) in rad of unit quaternion q."""
    roll = math.atan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2))
    s = 2 * (q0 * q2 - q3 * q1)
    s = min(1.0, max(-1.0, s))
    pitch = math.asin(s)
    yaw = math.atan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 * q2 + q3 * q3))
    return roll, pitch, yaw


@kernel
def euler_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of ZYX Euler angles in rad."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


@kernel
def body_rates_to_euler_rates(roll: float, pitch: float, p: float, q: float,
                              r: float) -> tuple[float, float, float]:
    """Euler-angle rates (rad/s) from body rates p, q, r (rad/s) at the given attitude."""
    sphi, cphi = sin_cos(roll)
    sth, cth = sin_cos(pitch)
    if abs(cth) < 1e-6:
        cth = 1e-6
    tth = sth / cth
    return (p + sphi * tth * q + cphi * tth * r, cphi * q - sphi * r, (sphi * q + cphi * r) / cth)


@kernel(inline=True)
def rigid_body_rates(s: tuple, fx: float, fy: float, fz: float, tx: float, ty: float,
                     tz: float, wind_ned: np.ndarray, mass: float, ixx: float, iyy: float,
                     izz: float, gravity: float, drag: float) -> tuple:
    """6-DOF Newton-Euler: d/dt of (vel_ned 3, quat 4, rates_body 3), a 10-tuple.

    ``s`` holds a full-plant state from slot 3 on (vel_ned, quat, rates_body, ...).
    Force (fx, fy, fz) N and torque (tx, ty, tz) N m in body FRD; drag acts on the
    air-relative velocity.  Scalars in and out, so an RK4 step keeps its stages in
    registers.
    """
    v0, v1, v2 = s[0], s[1], s[2]
    q0, q1, q2, q3 = s[3], s[4], s[5], s[6]
    p, q, r = s[7], s[8], s[9]
    n0, n1, n2 = quat_rotate(q0, q1, q2, q3, fx, fy, fz)
    return ((n0 - drag * (v0 - wind_ned[0])) / mass,
            (n1 - drag * (v1 - wind_ned[1])) / mass,
            (n2 - drag * (v2 - wind_ned[2])) / mass + gravity,
            0.5 * (-q1 * p - q2 * q - q3 * r),
            0.5 * (q0 * p + q2 * r - q3 * q),
            0.5 * (q0 * q - q1 * r + q3 * p),
            0.5 * (q0 * r + q1 * q - q2 * p),
            (tx - (izz - iyy) * q * r) / ixx,
            (ty - (ixx - izz) * p * r) / iyy,
            (tz - (iyy - ixx) * p * q) / izz)
