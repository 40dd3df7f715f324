"""Tri-copter actuators: geometry, rotors, tail servo and motor lag (the full plant).

Geometry (body FRD): front-right rotor at +60 deg from the nose, front-left at -60 deg,
tail at 180 deg, all at the arm length L.  Thrust T = kf*w^2 along -z body (the tail
rotor's axis tilted by the servo angle about the tail arm: n3 = (0, sin d, -cos d)),
reaction torque Q = km*w^2 along the rotor axis times the spin sign.  Front rotors
counter-rotate (signs +1, -1) and cancel; the tail's reaction torque (sign -1) is
trimmed by tilting it about 9 deg.

The plant takes actuator commands (rotor speeds, tail tilt); turning (U1..U4) into them
is the control side's job (``autopilot.control.allocation``).
"""

from __future__ import annotations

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
    P_MOTOR_TAU,
    P_SERVO_LIM,
    P_SERVO_RATE,
    P_SERVO_TAU,
    P_WMAX,
)
from sim.rigid_body import rigid_body_rates
from sim.trig import sin_cos

SPIN_FRONT_RIGHT = 1.0
SPIN_FRONT_LEFT = -1.0
SPIN_TAIL = -1.0


@kernel(inline=True)
def full_rates(s: tuple, cmd: np.ndarray, wind_ned: np.ndarray, pp: np.ndarray) -> tuple:
    """d/dt of a full-plant state's slots 3..16 (everything but the position), a 14-tuple.

    s: those 14 slots (vel_ned, quat, rates_body, rotor speeds, tail tilt);
    cmd: commanded rotor speeds (3, rad/s) and tail tilt (rad).
    """
    kf, km = pp[P_KF], pp[P_KM]
    L = pp[P_ARM]
    sa, ca = pp[P_FRONT_SIN], pp[P_FRONT_COS]
    w1, w2, w3 = max(s[10], 0.0), max(s[11], 0.0), max(s[12], 0.0)
    tilt = s[13]
    t1, t2, t3 = kf * w1 * w1, kf * w2 * w2, kf * w3 * w3
    q3_ = km * w3 * w3
    sd, cd = sin_cos(tilt)
    # Arm moments r x F, plus reaction torques s*Q*n along each rotor axis.
    tx = -L * sa * t1 + L * sa * t2
    ty = L * ca * (t1 + t2) - L * t3 * cd + SPIN_TAIL * q3_ * sd
    tz = -L * t3 * sd - SPIN_FRONT_RIGHT * km * w1 * w1 - SPIN_FRONT_LEFT * km * w2 * w2 \
        - SPIN_TAIL * q3_ * cd
    body = rigid_body_rates(s, 0.0, t3 * sd, -(t1 + t2 + t3 * cd), tx, ty, tz, wind_ned,
                            pp[P_MASS], pp[P_IXX], pp[P_IYY], pp[P_IZZ], pp[P_G],
                            pp[P_DRAG])
    wmax = pp[P_WMAX]
    tau = pp[P_MOTOR_TAU]
    lim = pp[P_SERVO_LIM]
    tc = min(max(cmd[3], -lim), lim)
    rate = (tc - tilt) / pp[P_SERVO_TAU]
    rmax = pp[P_SERVO_RATE]
    return body + ((min(max(cmd[0], 0.0), wmax) - s[10]) / tau,
                   (min(max(cmd[1], 0.0), wmax) - s[11]) / tau,
                   (min(max(cmd[2], 0.0), wmax) - s[12]) / tau,
                   min(max(rate, -rmax), rmax))


@kernel(inline=True)
def full_state_tail(x: np.ndarray) -> tuple:
    """Slots 3..16 of a full-plant state (all but the position) as a 14-tuple."""
    return (x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11], x[12], x[13], x[14],
            x[15], x[16])


@kernel(inline=True)
def full_derivative(x: np.ndarray, cmd: np.ndarray, wind_ned: np.ndarray, pp: np.ndarray,
                    out: np.ndarray) -> None:
    """Write d(state)/dt of the 17-state full plant into ``out``.

    cmd: commanded rotor speeds (3, rad/s) and tail tilt (rad).
    """
    d = full_rates(full_state_tail(x), cmd, wind_ned, pp)
    out[0], out[1], out[2] = x[3], x[4], x[5]
    for i in range(14):
        out[3 + i] = d[i]
