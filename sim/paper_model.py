"""The paper's plant, eqs. 4-9 exactly as printed, in NED with inputs U1..U4.

The paper's z is altitude (up): z_ned = -z_paper, so eq. 6 becomes
vd_dot = g - cos(phi)cos(theta) U1/m.  Wind acts through a linear drag term.
"""

from __future__ import annotations

import numpy as np

from sim.jit import kernel
from sim.params import P_DRAG, P_G, P_IXX, P_IYY, P_IZZ, P_MASS
from sim.trig import sin_cos


@kernel(inline=True)
def paper_accelerations(roll: float, pitch: float, vn: float, ve: float, vd: float,
                        roll_rate: float, pitch_rate: float, yaw_rate: float,
                        u: np.ndarray, wind_ned: np.ndarray, pp: np.ndarray
                        ) -> tuple[float, float, float, float, float, float]:
    """Eqs. 4-9: (vn, ve, vd) dot in m/s^2 and the Euler rates' dot in rad/s^2.

    The only part of the paper plant's derivative that is not a copy of the state
    (position dot = velocity, Euler angles dot = Euler rates); taken as scalars so that
    an RK4 step can keep its stages in registers.
    """
    m = pp[P_MASS]
    ixx, iyy, izz = pp[P_IXX], pp[P_IYY], pp[P_IZZ]
    drag = pp[P_DRAG]
    sphi, cphi = sin_cos(roll)
    sth, cth = sin_cos(pitch)
    u1 = u[0]
    return (-sth / m * u1 - drag / m * (vn - wind_ned[0]),                       # eq. 4
            sphi * cth / m * u1 - drag / m * (ve - wind_ned[1]),                 # eq. 5
            pp[P_G] - cphi * cth / m * u1 - drag / m * (vd - wind_ned[2]),       # eq. 6
            (iyy - izz) / ixx * yaw_rate * pitch_rate + u[1] / ixx,              # eq. 7
            (izz - ixx) / iyy * yaw_rate * roll_rate + u[2] / iyy,               # eq. 8
            (ixx - iyy) / izz * roll_rate * pitch_rate + u[3] / izz)             # eq. 9


@kernel(inline=True)
def paper_derivative(x: np.ndarray, u: np.ndarray, wind_ned: np.ndarray, pp: np.ndarray,
                     out: np.ndarray) -> None:
    """Write d(state)/dt of the 12-state paper plant into ``out``.

    x: state (12,), u: (U1 N, U2, U3, U4 N m), wind_ned: (3,) m/s, pp: packed params.
    """
    for i in range(3):
        out[i] = x[3 + i]
        out[6 + i] = x[9 + i]
    out[3], out[4], out[5], out[9], out[10], out[11] = paper_accelerations(
        x[6], x[7], x[3], x[4], x[5], x[9], x[10], x[11], u, wind_ned, pp)
