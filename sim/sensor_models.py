"""Sensor models: what an IMU, a GPS, a barometer and a compass read of the true state.

Pure kernels: the true kinematics, the sensors' own slowly varying state (biases, the GPS
error, the barometer drift), one row of standard normal draws and the packed
``SensorParams`` in; one sample row and the new sensor state out.  The caller draws the
normals from the flight's seeded generator, so a flight is reproducible bit for bit.

Sample row (``SAMPLE_*``): gyro rad/s body FRD, accelerometer specific force m/s^2 body,
barometric altitude m, magnetic field gauss body, GPS valid flag, GPS position NED m and
velocity NED m/s (taken at this instant; the filter sees it ``gps_lag_s`` later).
Sensor state (``SENSOR_STATE_SIZE``): gyro bias (3), accelerometer bias (3), GPS error
(3, first-order Gauss-Markov), barometer drift (1).
"""

from __future__ import annotations

import math

import numpy as np

from sim.jit import kernel
from sim.rigid_body import quat_rotate
from sim.sensor_params import (
    S_ACC_BIAS,
    S_ACC_NOISE,
    S_ACC_WALK,
    S_BARO_DRIFT,
    S_BARO_NOISE,
    S_GPS_ENABLE,
    S_GPS_GLITCH,
    S_GPS_NOISE,
    S_GPS_STD_H,
    S_GPS_STD_V,
    S_GPS_TAU,
    S_GPS_VEL_NOISE,
    S_GYRO_BIAS,
    S_GYRO_NOISE,
    S_GYRO_WALK,
    S_MAG_DECL,
    S_MAG_FIELD,
    S_MAG_INCL,
    S_MAG_NOISE,
    S_MAG_OFFSET,
)

GRAVITY_M_S2 = 9.81
SAMPLE_GYRO, SAMPLE_ACCEL, SAMPLE_BARO, SAMPLE_MAG = 0, 3, 6, 7
SAMPLE_GPS_VALID, SAMPLE_GPS_POS, SAMPLE_GPS_VEL = 10, 11, 14
SAMPLE_SIZE = 17
SENSOR_STATE_SIZE = 10
NORMALS_PER_STEP = 26
"""Standard normals one control period consumes (``sensor_step``'s ``z``)."""


def initial_sensor_state(sp: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Turn-on biases drawn from ``rng``; the GPS error from its stationary spread."""
    s = np.zeros(SENSOR_STATE_SIZE)
    s[0:3] = sp[S_GYRO_BIAS] * rng.standard_normal(3)
    s[3:6] = sp[S_ACC_BIAS] * rng.standard_normal(3)
    z = rng.standard_normal(3)
    s[6] = sp[S_GPS_STD_H] * z[0]
    s[7] = sp[S_GPS_STD_H] * z[1]
    s[8] = sp[S_GPS_STD_V] * z[2]
    return s


@kernel
def earth_field_ned(sp: np.ndarray) -> tuple[float, float, float]:
    """The earth's magnetic field in NED, gauss, from strength, inclination, declination."""
    h = sp[S_MAG_FIELD] * math.cos(sp[S_MAG_INCL])
    return (h * math.cos(sp[S_MAG_DECL]), h * math.sin(sp[S_MAG_DECL]),
            sp[S_MAG_FIELD] * math.sin(sp[S_MAG_INCL]))


@kernel
def sensor_step(s: np.ndarray, q: np.ndarray, q_end: np.ndarray, omega_b: np.ndarray,
                pos: np.ndarray, vel: np.ndarray, accel_ned: np.ndarray, z: np.ndarray,
                sp: np.ndarray, dt_s: float, gps_due: bool, out: np.ndarray) -> None:
    """One control period: write the sample row ``out`` and advance state ``s``.

    ``q`` and ``q_end`` the attitude (w, x, y, z; body FRD to NED) at the start and the
    end of the period, ``omega_b`` its mean body rate rad/s (the delta angle over
    ``dt_s``), ``pos`` and ``vel`` NED at its end, ``accel_ned`` its mean acceleration
    m/s^2 (the change of velocity over ``dt_s``: the accelerometer's specific force
    rotated with ``q`` then integrates to it exactly), ``z`` ``NORMALS_PER_STEP``
    standard normals, ``gps_due`` whether a fix is taken at the end.
    """
    for i in range(3):
        out[SAMPLE_GYRO + i] = omega_b[i] + s[i] + sp[S_GYRO_NOISE] * z[i]
    # specific force: (a - g) rotated into the body (conjugate rotation)
    fx, fy, fz = quat_rotate(q[0], -q[1], -q[2], -q[3], accel_ned[0], accel_ned[1],
                             accel_ned[2] - GRAVITY_M_S2)
    out[SAMPLE_ACCEL] = fx + s[3] + sp[S_ACC_NOISE] * z[6]
    out[SAMPLE_ACCEL + 1] = fy + s[4] + sp[S_ACC_NOISE] * z[7]
    out[SAMPLE_ACCEL + 2] = fz + s[5] + sp[S_ACC_NOISE] * z[8]
    out[SAMPLE_BARO] = -pos[2] + s[9] + sp[S_BARO_NOISE] * z[21]
    ex, ey, ez = earth_field_ned(sp)
    mx, my, mz = quat_rotate(q_end[0], -q_end[1], -q_end[2], -q_end[3], ex, ey, ez)
    out[SAMPLE_MAG] = mx + sp[S_MAG_OFFSET] + sp[S_MAG_NOISE] * z[23]
    out[SAMPLE_MAG + 1] = my + sp[S_MAG_OFFSET + 1] + sp[S_MAG_NOISE] * z[24]
    out[SAMPLE_MAG + 2] = mz + sp[S_MAG_OFFSET + 2] + sp[S_MAG_NOISE] * z[25]
    valid = gps_due and sp[S_GPS_ENABLE] > 0.5
    out[SAMPLE_GPS_VALID] = 1.0 if valid else 0.0
    for i in range(3):
        if valid:
            out[SAMPLE_GPS_POS + i] = (pos[i] + s[6 + i] + sp[S_GPS_GLITCH + i]
                                       + sp[S_GPS_NOISE] * z[15 + i])
            out[SAMPLE_GPS_VEL + i] = vel[i] + sp[S_GPS_VEL_NOISE] * z[18 + i]
        else:
            out[SAMPLE_GPS_POS + i] = 0.0
            out[SAMPLE_GPS_VEL + i] = 0.0
    # the slow states
    root_dt = math.sqrt(dt_s)
    for i in range(3):
        s[i] += sp[S_GYRO_WALK] * root_dt * z[3 + i]
        s[3 + i] += sp[S_ACC_WALK] * root_dt * z[9 + i]
    phi = math.exp(-dt_s / sp[S_GPS_TAU]) if sp[S_GPS_TAU] > 0 else 0.0
    drive = math.sqrt(max(0.0, 1.0 - phi * phi))
    s[6] = phi * s[6] + sp[S_GPS_STD_H] * drive * z[12]
    s[7] = phi * s[7] + sp[S_GPS_STD_H] * drive * z[13]
    s[8] = phi * s[8] + sp[S_GPS_STD_V] * drive * z[14]
    s[9] += sp[S_BARO_DRIFT] * root_dt * z[22]
