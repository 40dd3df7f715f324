"""An error-state extended Kalman filter: position, velocity, attitude, IMU biases, the
GPS's slowly varying error and the barometer's bias, from the sensor models' samples.

Pure kernels on arrays the caller owns: nominal state ``x`` (``X_*``), error covariance
``P`` (``D_*``), the packed ``EkfParams`` ``ep``.  ``ekf_predict`` integrates one IMU
sample (strapdown: attitude by the delta angle, velocity by the specific force rotated
with the attitude at the start of the period, plus gravity) and propagates ``P``; the
fusions (``ekf_fuse_gps``, ``ekf_fuse_baro``, ``ekf_fuse_mag``) are sequential
scalar updates with an innovation gate.  A test ratio is (innovation^2 / (gate^2 *
innovation variance)), summed over a sensor's axes as ArduPilot EKF3 does: above 1 the
measurement is refused and the state is left as it was.  The error state is injected
into the nominal state after every scalar update.

The GPS position error is modelled (a first-order Gauss-Markov process per horizontal
axis, as the sensor model draws it), so the covariance stays consistent with the truth.
Height comes from the barometer (EK3_SRC1_POSZ = baro), the vertical velocity from GPS.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.estimation.ekf_params import (
    E_ACC_NOISE,
    E_ACC_WALK,
    E_BARO_DRIFT,
    E_BARO_NOISE,
    E_GPS_NOISE,
    E_GPS_STD_H,
    E_GPS_TAU,
    E_GPS_VEL_NOISE,
    E_GYRO_NOISE,
    E_GYRO_WALK,
    E_HGT_GATE,
    E_INIT,
    E_MAG_GATE,
    E_MAG_NOISE,
    E_POS_GATE,
    E_VEL_GATE,
)
from sim.jit import kernel
from sim.rigid_body import quat_rotate

X_POS, X_VEL, X_QUAT, X_GBIAS, X_ABIAS, X_GPSERR, X_BBIAS = 0, 3, 6, 10, 13, 16, 18
X_SIZE = 19
D_POS, D_VEL, D_ATT, D_GBIAS, D_ABIAS, D_GPSERR, D_BBIAS = 0, 3, 6, 9, 12, 15, 17
D_SIZE = 18
GRAVITY_M_S2 = 9.81
RATIO_VEL, RATIO_POS, RATIO_HGT, RATIO_MAG = 0, 1, 2, 3
"""Slots of the test ratios array (``ratios``) the fusions write, as EKF_STATUS_REPORT."""


@kernel
def ekf_init(x: np.ndarray, P: np.ndarray, pos: np.ndarray, vel: np.ndarray,
             q: np.ndarray, ep: np.ndarray) -> None:
    """Start at ``pos``, ``vel``, ``q`` with zero biases and the initial spreads."""
    x[:] = 0.0
    x[X_POS:X_POS + 3] = pos
    x[X_VEL:X_VEL + 3] = vel
    x[X_QUAT:X_QUAT + 4] = q
    P[:, :] = 0.0
    spread_pos, spread_vel = ep[E_INIT], ep[E_INIT + 1]
    tilt, yaw = ep[E_INIT + 2], ep[E_INIT + 3]
    for i in range(3):
        P[D_POS + i, D_POS + i] = spread_pos * spread_pos
        P[D_VEL + i, D_VEL + i] = spread_vel * spread_vel
        P[D_GBIAS + i, D_GBIAS + i] = ep[E_INIT + 4] * ep[E_INIT + 4]
        P[D_ABIAS + i, D_ABIAS + i] = ep[E_INIT + 5] * ep[E_INIT + 5]
    P[D_ATT, D_ATT] = P[D_ATT + 1, D_ATT + 1] = tilt * tilt
    P[D_ATT + 2, D_ATT + 2] = yaw * yaw
    for i in range(2):
        P[D_GPSERR + i, D_GPSERR + i] = ep[E_GPS_STD_H] * ep[E_GPS_STD_H]
    P[D_BBIAS, D_BBIAS] = ep[E_INIT + 6] * ep[E_INIT + 6]


@kernel
def quat_mul_rotvec(q: np.ndarray, rx: float, ry: float, rz: float) -> None:
    """q <- q (x) exp(r / 2) for a body rotation vector r (rad), normalised."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle > 1e-12:
        s = math.sin(0.5 * angle) / angle
        dw, dx, dy, dz = math.cos(0.5 * angle), rx * s, ry * s, rz * s
    else:
        dw, dx, dy, dz = 1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz
    w, a, b, c = q[0], q[1], q[2], q[3]
    q[0] = w * dw - a * dx - b * dy - c * dz
    q[1] = w * dx + a * dw + b * dz - c * dy
    q[2] = w * dy - a * dz + b * dw + c * dx
    q[3] = w * dz + a * dy - b * dx + c * dw
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= n


@kernel
def rotation_matrix(q: np.ndarray, R: np.ndarray) -> None:
    """R (3, 3) body to NED of unit quaternion q."""
    for j in range(3):
        e0 = 1.0 if j == 0 else 0.0
        e1 = 1.0 if j == 1 else 0.0
        e2 = 1.0 if j == 2 else 0.0
        R[0, j], R[1, j], R[2, j] = quat_rotate(q[0], q[1], q[2], q[3], e0, e1, e2)


@kernel
def strapdown(nav: np.ndarray, wx: float, wy: float, wz: float, fx: float, fy: float,
              fz: float, dt_s: float) -> None:
    """Advance ``nav`` (position 0:3, velocity 3:6, quaternion 6:10, as ``X_*``) by one
    bias-corrected IMU sample: body rate rad/s and specific force m/s^2 over ``dt_s``,
    the force rotated with the attitude at the start of the period."""
    q = nav[X_QUAT:X_QUAT + 4]
    an, ae, ad = quat_rotate(q[0], q[1], q[2], q[3], fx, fy, fz)
    ad += GRAVITY_M_S2
    nav[X_POS] += nav[X_VEL] * dt_s + 0.5 * an * dt_s * dt_s
    nav[X_POS + 1] += nav[X_VEL + 1] * dt_s + 0.5 * ae * dt_s * dt_s
    nav[X_POS + 2] += nav[X_VEL + 2] * dt_s + 0.5 * ad * dt_s * dt_s
    nav[X_VEL] += an * dt_s
    nav[X_VEL + 1] += ae * dt_s
    nav[X_VEL + 2] += ad * dt_s
    quat_mul_rotvec(q, wx * dt_s, wy * dt_s, wz * dt_s)


@kernel
def ekf_predict(x: np.ndarray, P: np.ndarray, gyro: np.ndarray, accel: np.ndarray,
                dt_s: float, ep: np.ndarray) -> None:
    """Integrate one IMU sample (rad/s, m/s^2 body) over ``dt_s`` and propagate ``P``."""
    wx, wy, wz = (gyro[0] - x[X_GBIAS], gyro[1] - x[X_GBIAS + 1], gyro[2] - x[X_GBIAS + 2])
    fx, fy, fz = (accel[0] - x[X_ABIAS], accel[1] - x[X_ABIAS + 1],
                  accel[2] - x[X_ABIAS + 2])
    R = np.empty((3, 3))
    rotation_matrix(x[X_QUAT:X_QUAT + 4], R)
    strapdown(x, wx, wy, wz, fx, fy, fz, dt_s)
    tau = ep[E_GPS_TAU]
    phi = math.exp(-dt_s / tau) if tau > 0 else 0.0
    x[X_GPSERR] *= phi
    x[X_GPSERR + 1] *= phi
    # transition of the error state, Phi = I + G: G's non-zeros as (row, col, value)
    rows = np.empty(40, dtype=np.int64)
    cols = np.empty(40, dtype=np.int64)
    vals = np.empty(40)
    m = 0
    for i in range(3):
        rows[m], cols[m], vals[m] = D_POS + i, D_VEL + i, dt_s
        m += 1
    # d(dv)/dt = -R [f]x dtheta - R dba
    fm = np.array([[0.0, -fz, fy], [fz, 0.0, -fx], [-fy, fx, 0.0]])
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += R[i, k] * fm[k, j]
            rows[m], cols[m], vals[m] = D_VEL + i, D_ATT + j, -acc * dt_s
            rows[m + 1], cols[m + 1], vals[m + 1] = D_VEL + i, D_ABIAS + j, -R[i, j] * dt_s
            m += 2
    # d(dtheta)/dt = -[w]x dtheta - dbg
    for r_, c_, v_ in ((D_ATT, D_ATT + 1, wz * dt_s), (D_ATT, D_ATT + 2, -wy * dt_s),
                       (D_ATT + 1, D_ATT, -wz * dt_s), (D_ATT + 1, D_ATT + 2, wx * dt_s),
                       (D_ATT + 2, D_ATT, wy * dt_s), (D_ATT + 2, D_ATT + 1, -wx * dt_s)):
        rows[m], cols[m], vals[m] = r_, c_, v_
        m += 1
    for i in range(3):
        rows[m], cols[m], vals[m] = D_ATT + i, D_GBIAS + i, -dt_s
        m += 1
    for i in range(2):
        rows[m], cols[m], vals[m] = D_GPSERR + i, D_GPSERR + i, phi - 1.0
        m += 1
    # P <- (I + G) P (I + G)^T + Q = P + A + A^T + A G^T, with A = G P
    A = np.zeros((D_SIZE, D_SIZE))
    for e in range(m):
        r_, c_, v_ = rows[e], cols[e], vals[e]
        for j in range(D_SIZE):
            A[r_, j] += v_ * P[c_, j]
    AG = np.zeros((D_SIZE, D_SIZE))
    for e in range(m):
        r_, c_, v_ = rows[e], cols[e], vals[e]
        for i in range(D_SIZE):
            AG[i, r_] += A[i, c_] * v_
    for i in range(D_SIZE):
        for j in range(i, D_SIZE):
            v_ = P[i, j] + A[i, j] + A[j, i] + AG[i, j]
            P[i, j] = v_
            P[j, i] = v_
    va = (ep[E_ACC_NOISE] * dt_s) ** 2
    vg = (ep[E_GYRO_NOISE] * dt_s) ** 2
    for i in range(3):
        P[D_VEL + i, D_VEL + i] += va
        P[D_ATT + i, D_ATT + i] += vg
        P[D_GBIAS + i, D_GBIAS + i] += ep[E_GYRO_WALK] ** 2 * dt_s
        P[D_ABIAS + i, D_ABIAS + i] += ep[E_ACC_WALK] ** 2 * dt_s
    drive = ep[E_GPS_STD_H] ** 2 * (1.0 - phi * phi)
    P[D_GPSERR, D_GPSERR] += drive
    P[D_GPSERR + 1, D_GPSERR + 1] += drive
    P[D_BBIAS, D_BBIAS] += ep[E_BARO_DRIFT] ** 2 * dt_s


@kernel
def inject(x: np.ndarray, dx: np.ndarray) -> None:
    """Add the error state ``dx`` to the nominal state (attitude by rotation)."""
    for i in range(3):
        x[X_POS + i] += dx[D_POS + i]
        x[X_VEL + i] += dx[D_VEL + i]
        x[X_GBIAS + i] += dx[D_GBIAS + i]
        x[X_ABIAS + i] += dx[D_ABIAS + i]
    x[X_GPSERR] += dx[D_GPSERR]
    x[X_GPSERR + 1] += dx[D_GPSERR + 1]
    x[X_BBIAS] += dx[D_BBIAS]
    quat_mul_rotvec(x[X_QUAT:X_QUAT + 4], dx[D_ATT], dx[D_ATT + 1], dx[D_ATT + 2])


@kernel
def innovation_variance(P: np.ndarray, h: np.ndarray, r: float) -> float:
    """h P h^T + r."""
    s = r
    for i in range(D_SIZE):
        if h[i] != 0.0:
            for j in range(D_SIZE):
                s += h[i] * P[i, j] * h[j]
    return s


@kernel
def fuse_scalar(x: np.ndarray, P: np.ndarray, h: np.ndarray, innovation: float,
                r: float) -> None:
    """The Kalman update of one scalar measurement (Joseph-stabilised by symmetry)."""
    Ph = np.zeros(D_SIZE)
    for i in range(D_SIZE):
        acc = 0.0
        for j in range(D_SIZE):
            acc += P[i, j] * h[j]
        Ph[i] = acc
    s = r
    for i in range(D_SIZE):
        s += h[i] * Ph[i]
    dx = np.empty(D_SIZE)
    for i in range(D_SIZE):
        dx[i] = Ph[i] / s * innovation
    for i in range(D_SIZE):
        ki = Ph[i] / s
        for j in range(i, D_SIZE):
            v = P[i, j] - ki * Ph[j]
            P[i, j] = v
            P[j, i] = v
    inject(x, dx)


@kernel
def ekf_fuse_gps(x: np.ndarray, P: np.ndarray, pos: np.ndarray, vel: np.ndarray,
                 ep: np.ndarray, ratios: np.ndarray) -> bool:
    """Fuse a GPS fix (NED position m, velocity m/s): velocity on three axes, then the
    horizontal position; each group only if its test ratio is at most 1.  Returns
    whether the position was fused."""
    h = np.zeros(D_SIZE)
    rv = ep[E_GPS_VEL_NOISE] ** 2
    num = den = 0.0
    for i in range(3):
        h[:] = 0.0
        h[D_VEL + i] = 1.0
        nu = vel[i] - x[X_VEL + i]
        num += nu * nu
        den += innovation_variance(P, h, rv)
    ratios[RATIO_VEL] = num / (ep[E_VEL_GATE] ** 2 * den)
    if ratios[RATIO_VEL] <= 1.0:
        for i in range(3):
            h[:] = 0.0
            h[D_VEL + i] = 1.0
            fuse_scalar(x, P, h, vel[i] - x[X_VEL + i], rv)
    rp = ep[E_GPS_NOISE] ** 2
    num = den = 0.0
    for i in range(2):
        h[:] = 0.0
        h[D_POS + i] = 1.0
        h[D_GPSERR + i] = 1.0
        nu = pos[i] - x[X_POS + i] - x[X_GPSERR + i]
        num += nu * nu
        den += innovation_variance(P, h, rp)
    ratios[RATIO_POS] = num / (ep[E_POS_GATE] ** 2 * den)
    if ratios[RATIO_POS] > 1.0:
        return False
    for i in range(2):
        h[:] = 0.0
        h[D_POS + i] = 1.0
        h[D_GPSERR + i] = 1.0
        fuse_scalar(x, P, h, pos[i] - x[X_POS + i] - x[X_GPSERR + i], rp)
    return True


@kernel
def ekf_fuse_baro(x: np.ndarray, P: np.ndarray, alt_m: float, ep: np.ndarray,
                  ratios: np.ndarray) -> bool:
    """Fuse a barometric altitude (m up, biased by the baro bias state)."""
    h = np.zeros(D_SIZE)
    h[D_POS + 2] = -1.0
    h[D_BBIAS] = 1.0
    r = ep[E_BARO_NOISE] ** 2
    nu = alt_m - (-x[X_POS + 2] + x[X_BBIAS])
    ratios[RATIO_HGT] = nu * nu / (ep[E_HGT_GATE] ** 2 * innovation_variance(P, h, r))
    if ratios[RATIO_HGT] > 1.0:
        return False
    fuse_scalar(x, P, h, nu, r)
    return True


@kernel
def predicted_field(q: np.ndarray, earth: np.ndarray) -> tuple[float, float, float]:
    """The body field (gauss) attitude ``q`` predicts for the earth field ``earth`` NED."""
    return quat_rotate(q[0], -q[1], -q[2], -q[3], earth[0], earth[1], earth[2])


@kernel
def field_row(q: np.ndarray, earth: np.ndarray, axis: int, h: np.ndarray) -> float:
    """Write into ``h`` the Jacobian row of body field axis ``axis`` (d m / d dtheta =
    [m]x, m the predicted body field) and return that axis' predicted value."""
    mx, my, mz = predicted_field(q, earth)
    h[:] = 0.0
    if axis == 0:
        h[D_ATT + 1], h[D_ATT + 2] = -mz, my
        return mx
    if axis == 1:
        h[D_ATT], h[D_ATT + 2] = mz, -mx
        return my
    h[D_ATT], h[D_ATT + 1] = -my, mx
    return mz


@kernel
def ekf_fuse_mag(x: np.ndarray, P: np.ndarray, mag: np.ndarray, earth: np.ndarray,
                 ep: np.ndarray, ratios: np.ndarray) -> bool:
    """Fuse a compass sample (body field, gauss) on its three axes against the earth
    field ``earth`` (NED gauss) rotated by the attitude: it corrects heading and tilt."""
    q = x[X_QUAT:X_QUAT + 4]
    h = np.zeros(D_SIZE)
    r = ep[E_MAG_NOISE] ** 2
    num = den = 0.0
    for axis in range(3):
        nu = mag[axis] - field_row(q, earth, axis, h)
        num += nu * nu
        den += innovation_variance(P, h, r)
    ratios[RATIO_MAG] = num / (ep[E_MAG_GATE] ** 2 * den)
    if ratios[RATIO_MAG] > 1.0:
        return False
    for axis in range(3):
        nu = mag[axis] - field_row(x[X_QUAT:X_QUAT + 4], earth, axis, h)
        fuse_scalar(x, P, h, nu, r)
    return True
