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
def paper_derivative(x: np.ndarray, u: np.ndarray, wind_ned: np.ndarray, pp: np.ndarray,
                     out: np.ndarray) -> None:
    """Write d(state)/dt of the 12-state paper plant into ``out``.

    x: state (12,), u: (U1 N, U2, U3, U4 N m), wind_ned: (3,) m/s, pp: packed params.
    """
    m = pp[P_MASS]
    ixx, iyy, izz = pp[P_IXX], pp[P_IYY], pp[P_IZZ]
    drag = pp[P_DRAG]
    sphi, cphi = sin_cos(x[6])
    sth, cth = sin_cos(x[7])
    phid, thetad, psid = x[9], x[10], x[11]
    u1 = u[0]
    out[0] = x[3]
    out[1] = x[4]
    out[2] = x[5]
    out[3] = -sth / m * u1 - drag / m * (x[3] - wind_ned[0])                      # eq. 4
    out[4] = sphi * cth / m * u1 - drag / m * (x[4] - wind_ned[1])                # eq. 5
    out[5] = pp[P_G] - cphi * cth / m * u1 - drag / m * (x[5] - wind_ned[2])      # eq. 6
    out[6] = phid
    out[7] = thetad
    out[8] = psid
    out[9] = (iyy - izz) / ixx * psid * thetad + u[1] / ixx                          # eq. 7
    out[10] = (izz - ixx) / iyy * psid * phid + u[2] / iyy                           # eq. 8
    out[11] = (ixx - iyy) / izz * phid * thetad + u[3] / izz                         # eq. 9
