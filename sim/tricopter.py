"""Tri-copter actuators: geometry, rotors, tail servo, motor lag, the mixer and its inverse.

Geometry (body FRD): front-right rotor at +60 deg from the nose, front-left at -60 deg,
tail at 180 deg, all at the arm length L.  Thrust T = kf*w^2 along -z body (the tail
rotor's axis tilted by the servo angle about the tail arm: n3 = (0, sin d, -cos d)),
reaction torque Q = km*w^2 along the rotor axis times the spin sign.  Front rotors
counter-rotate (signs +1, -1) and cancel; the tail's reaction torque (sign -1) is
trimmed by tilting it about 9 deg.

With A = T3*cos(d) and B = T3*sin(d), (U1, U2, U3, U4) = M @ (T1, T2, A, B) exactly:
U1 = T1 + T2 + A                      (thrust along -z body, N)
U2 = L sin(a) (T2 - T1)               (roll torque, N m)
U3 = L cos(a) (T1 + T2) - L A + s3 k B
U4 = -k s1 T1 - k s2 T2 - s3 k A - L B
with k = km/kf.  The tail side force B is not part of U: the controllers see it as a
disturbance, as on a real tri-copter.
"""

from __future__ import annotations

import math

import numpy as np

from sim.jit import kernel
from sim.params import (
    P_ARM,
    P_DRAG,
    P_FRONT_COS,
    P_FRONT_SIN,
    P_G,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_KF,
    P_KM,
    P_MASS,
    P_MIX,
    P_MIX_INV,
    P_MOTOR_TAU,
    P_SERVO_LIM,
    P_SERVO_RATE,
    P_SERVO_TAU,
    P_WMAX,
)
from sim.rigid_body import rigid_body_derivative
from sim.trig import sin_cos

SPIN_FRONT_RIGHT = 1.0
SPIN_FRONT_LEFT = -1.0
SPIN_TAIL = -1.0


def mixer_matrix(arm_m: float, front_angle_rad: float, k_m: float) -> np.ndarray:
    """The 4x4 matrix M with (U1..U4) = M @ (T1, T2, A, B); ``k_m`` = km/kf in m."""
    s1, s2, s3 = SPIN_FRONT_RIGHT, SPIN_FRONT_LEFT, SPIN_TAIL
    sa, ca = math.sin(front_angle_rad), math.cos(front_angle_rad)
    L = arm_m
    return np.array([
        [1.0, 1.0, 1.0, 0.0],
        [-L * sa, L * sa, 0.0, 0.0],
        [L * ca, L * ca, -L, s3 * k_m],
        [-k_m * s1, -k_m * s2, -s3 * k_m, -L],
    ])


@kernel
def mix(u: np.ndarray, pp: np.ndarray, out: np.ndarray) -> int:
    """Map (U1..U4) to commanded rotor speeds (3, rad/s) and tail tilt (rad) in ``out`` (4,).

    Saturates with attitude over thrust (as ArduPilot's AP_MotorsTri): U1 is moved as
    little as needed to keep every rotor within [0, T_max]; if no U1 fits, roll and pitch
    are scaled down by the largest factor that fits (bisection to 1e-6), so the torque
    that is available is used.  Yaw acts through the servo (B) and is only limited by
    the tilt range, as on ArduPilot's tri frame.  Returns 1 if anything saturated, else 0.
    """
    kf = pp[P_KF]
    t_max = kf * pp[P_WMAX] * pp[P_WMAX]
    tilt_lim = pp[P_SERVO_LIM]
    u1 = u[0]
    saturated = 0
    frp = 1.0
    lo, hi = _u1_interval(pp, u, 1.0, t_max)
    if lo > hi:
        saturated = 1
        # Bisect for the largest scale with a U1 range; frp 0 and an empty range when
        # yaw alone does not fit (the rotors are then clamped below).
        frp = 0.0
        lo, hi = _u1_interval(pp, u, 0.0, t_max)
        if lo <= hi:
            f_bad = 1.0
            for _ in range(20):
                mid = 0.5 * (frp + f_bad)
                a, b = _u1_interval(pp, u, mid, t_max)
                if a <= b:
                    frp, lo, hi = mid, a, b
                else:
                    f_bad = mid
    u1c = min(max(u1, lo), hi) if lo <= hi else u1
    if u1c != u1:
        saturated = 1
    t1 = _row(pp, 0, frp * u[1], frp * u[2], u[3]) + _col(pp, 0) * u1c
    t2 = _row(pp, 1, frp * u[1], frp * u[2], u[3]) + _col(pp, 1) * u1c
    a = _row(pp, 2, frp * u[1], frp * u[2], u[3]) + _col(pp, 2) * u1c
    b = _row(pp, 3, frp * u[1], frp * u[2], u[3]) + _col(pp, 3) * u1c
    t1 = min(max(t1, 0.0), t_max)
    t2 = min(max(t2, 0.0), t_max)
    a = max(a, 1e-9)
    tilt = math.atan2(b, a)
    if tilt > tilt_lim:
        tilt = tilt_lim
        saturated = 1
    elif tilt < -tilt_lim:
        tilt = -tilt_lim
        saturated = 1
    # Keep the tail's vertical component A when the tilt grows (AP_MotorsTri does so).
    t3 = min(a / math.cos(tilt), t_max)
    out[0] = math.sqrt(t1 / kf)
    out[1] = math.sqrt(t2 / kf)
    out[2] = math.sqrt(t3 / kf)
    out[3] = tilt
    return saturated


@kernel(inline=True)
def _u1_interval(pp: np.ndarray, u: np.ndarray, frp: float, t_max: float
                 ) -> tuple[float, float]:
    """The U1 range (N) keeping every rotor in [0, T_max] with roll and pitch scaled by
    ``frp``; empty (lo > hi) if there is none."""
    a0 = _row(pp, 0, frp * u[1], frp * u[2], u[3])
    a1 = _row(pp, 1, frp * u[1], frp * u[2], u[3])
    a2 = _row(pp, 2, frp * u[1], frp * u[2], u[3])
    a3 = _row(pp, 3, frp * u[1], frp * u[2], u[3])
    b_est = a3 + _col(pp, 3) * u[0]
    a_top = math.sqrt(max(t_max * t_max - b_est * b_est, 0.0))
    lo, hi = -1e30, 1e30
    lo, hi = _interval(a0, _col(pp, 0), t_max, lo, hi)
    lo, hi = _interval(a1, _col(pp, 1), t_max, lo, hi)
    lo, hi = _interval(a2, _col(pp, 2), a_top, lo, hi)
    return lo, hi


@kernel(inline=True)
def _col(pp: np.ndarray, i: int) -> float:
    """Entry i of M^-1's first column: thrust of actuator i per newton of U1."""
    return pp[P_MIX_INV + 4 * i]


@kernel(inline=True)
def _row(pp: np.ndarray, i: int, u2: float, u3: float, u4: float) -> float:
    """Actuator i's share of the torques (U2, U3, U4) through M^-1."""
    b = P_MIX_INV + 4 * i
    return pp[b + 1] * u2 + pp[b + 2] * u3 + pp[b + 3] * u4


@kernel
def _interval(att: float, col: float, top: float, lo: float, hi: float
              ) -> tuple[float, float]:
    """Narrow [lo, hi] of U1 so that att + col*U1 stays within [0, top]."""
    if col > 0:
        lo = max(lo, (0.0 - att) / col)
        hi = min(hi, (top - att) / col)
    elif col < 0:
        lo = max(lo, (top - att) / col)
        hi = min(hi, (0.0 - att) / col)
    elif att < 0.0 or att > top:
        lo, hi = 1.0, -1.0
    return lo, hi


@kernel
def unmix(rotor_speeds_rad_s: np.ndarray, tilt_rad: float, pp: np.ndarray,
          out: np.ndarray) -> None:
    """Inverse of ``mix``: actual rotor speeds (3,) and tilt to (U1..U4) in ``out`` (4,)."""
    kf = pp[P_KF]
    t1 = kf * rotor_speeds_rad_s[0] ** 2
    t2 = kf * rotor_speeds_rad_s[1] ** 2
    t3 = kf * rotor_speeds_rad_s[2] ** 2
    a = t3 * math.cos(tilt_rad)
    b = t3 * math.sin(tilt_rad)
    for i in range(4):
        r = P_MIX + 4 * i
        out[i] = pp[r] * t1 + pp[r + 1] * t2 + pp[r + 2] * a + pp[r + 3] * b


@kernel(inline=True)
def full_derivative(x: np.ndarray, cmd: np.ndarray, wind_ned: np.ndarray, pp: np.ndarray,
                    out: np.ndarray) -> None:
    """Write d(state)/dt of the 17-state full plant into ``out``.

    cmd: commanded rotor speeds (3, rad/s) and tail tilt (rad).
    """
    kf, km = pp[P_KF], pp[P_KM]
    L = pp[P_ARM]
    sa, ca = pp[P_FRONT_SIN], pp[P_FRONT_COS]
    w1, w2, w3 = max(x[13], 0.0), max(x[14], 0.0), max(x[15], 0.0)
    tilt = x[16]
    t1, t2, t3 = kf * w1 * w1, kf * w2 * w2, kf * w3 * w3
    q3_ = km * w3 * w3
    sd, cd = sin_cos(tilt)
    # Arm moments r x F, plus reaction torques s*Q*n along each rotor axis.
    tx = -L * sa * t1 + L * sa * t2
    ty = L * ca * (t1 + t2) - L * t3 * cd + SPIN_TAIL * q3_ * sd
    tz = -L * t3 * sd - SPIN_FRONT_RIGHT * km * w1 * w1 - SPIN_FRONT_LEFT * km * w2 * w2 \
        - SPIN_TAIL * q3_ * cd
    rigid_body_derivative(x, 0.0, t3 * sd, -(t1 + t2 + t3 * cd), tx, ty, tz, wind_ned,
                          pp[P_MASS], pp[P_IXX], pp[P_IYY], pp[P_IZZ], pp[P_G], pp[P_DRAG],
                          out)
    wmax = pp[P_WMAX]
    tau = pp[P_MOTOR_TAU]
    for i in range(3):
        wc = min(max(cmd[i], 0.0), wmax)
        out[13 + i] = (wc - x[13 + i]) / tau
    lim = pp[P_SERVO_LIM]
    tc = min(max(cmd[3], -lim), lim)
    rate = (tc - tilt) / pp[P_SERVO_TAU]
    rmax = pp[P_SERVO_RATE]
    out[16] = min(max(rate, -rmax), rmax)


def hover_trim(pp: np.ndarray, yaw_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Full-plant hover equilibrium: (state (17,), command (4,)) at the origin.

    Solves for zero torque and a net thrust of m*g; the tail side force is balanced by a
    small roll angle, as a real tri-copter hovers.
    """
    from sim.rigid_body import euler_to_quat

    m, g = pp[P_MASS], pp[P_G]
    minv = pp[P_MIX_INV:P_MIX_INV + 16].reshape(4, 4)
    u1 = m * g
    for _ in range(50):
        t1, t2, a, b = minv @ np.array([u1, 0.0, 0.0, 0.0])
        u1 = u1 * m * g / math.hypot(u1, b)
    t1, t2, a, b = minv @ np.array([u1, 0.0, 0.0, 0.0])
    roll = math.atan2(-b, u1)
    kf = pp[P_KF]
    t3 = math.hypot(a, b)
    w = np.sqrt(np.array([t1, t2, t3]) / kf)
    tilt = math.atan2(b, a)
    x = np.zeros(17)
    x[6:10] = euler_to_quat(roll, 0.0, yaw_rad)
    x[13:16] = w
    x[16] = tilt
    cmd = np.array([w[0], w[1], w[2], tilt])
    return x, cmd
