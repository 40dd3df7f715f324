"""Sensor models: what an IMU, a GPS, a barometer and a compass read of the true state.

Pure kernels: the true kinematics, the sensors' own slowly varying state (biases, the GPS
error, the barometer drift), one row of standard normal draws and the packed
``SensorParams`` in; one sample row and the new sensor state out.  The caller draws the
normals from the flight's seeded generator, so a flight is reproducible bit for bit.

Sample row (``SAMPLE_*``): gyro rad/s body FRD, accelerometer specific force m/s^2 body,
barometric altitude m, magnetic field gauss body, GPS valid flag, GPS position NED m and
velocity NED m/s (taken at this instant; the filter sees it ``gps_lag_s`` later).
Sensor state (``SENSOR_STATE_SIZE``): gyro bias (3), accelerometer bias (3), GPS error
(3, first-order Gauss-Markov), barometer drift (1), then the accelerometer's vibration
monitor (7, ``VIBE_*``: written, never read by the models), as ArduPilot's
AP_InertialSensor computes it from every sample: a ``VIBE_FLOOR_HZ`` low-pass of the
accelerometer (3), a ``VIBE_FILTER_HZ`` low-pass of the square of the sample's difference
from it (3; VIBRATION is its square root), and a started flag (1; both filters start
from the first sample).

Vibration (``accel_vibe_m_s2`` > 0) widens the accelerometer's white noise to
sqrt(noise^2 + (vibe * thrust ratio)^2) with the same draws: thrust goes with rotor
speed squared, and so does a rotor's imbalance force.  At 0 the noise is bit for bit
the plain sensor's.
"""

from __future__ import annotations

import math

import numpy as np

from sim.jit import kernel
from sim.rigid_body import quat_rotate
from sim.sensor_params import (
    S_ACC_BIAS,
    S_ACC_NOISE,
    S_ACC_OFFSET,
    S_ACC_VIBE,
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
VIBE_FLOOR, VIBE_MEAN_SQUARE, VIBE_STARTED = 10, 13, 16
"""Slots of the vibration monitor in the sensor state (module docstring)."""
VIBE_FLOOR_HZ = 5.0
"""AP_InertialSensor's accel vibe floor filter (AP_INERTIAL_SENSOR_ACCEL_VIBE_FLOOR_FILT_HZ)."""
VIBE_FILTER_HZ = 2.0
"""Its filter of the squared difference (AP_INERTIAL_SENSOR_ACCEL_VIBE_FILT_HZ)."""
SENSOR_STATE_SIZE = 17
NORMALS_PER_STEP = 26
"""Standard normals one control period consumes (``sensor_step``'s ``z``)."""


def initial_sensor_state(sp: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Turn-on biases drawn from ``rng``; the GPS error from its stationary spread; the
    vibration monitor not started."""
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


@kernel(inline=True)
def low_pass_alpha(cutoff_hz: float, dt_s: float) -> float:
    """The gain of a first-order low-pass at ``cutoff_hz`` sampled every ``dt_s`` (as
    ArduPilot's LowPassFilter: dt / (dt + 1 / (2 pi fc)))."""
    return dt_s / (dt_s + 1.0 / (2.0 * math.pi * cutoff_hz))


@kernel(inline=True)
def vibration_monitor(s: np.ndarray, accel: np.ndarray, dt_s: float) -> None:
    """Advance the vibration monitor (module docstring) with one accelerometer sample."""
    if s[VIBE_STARTED] == 0.0:
        for i in range(3):
            s[VIBE_FLOOR + i] = accel[i]
            s[VIBE_MEAN_SQUARE + i] = 0.0
        s[VIBE_STARTED] = 1.0
        return
    a_floor = low_pass_alpha(VIBE_FLOOR_HZ, dt_s)
    a_vibe = low_pass_alpha(VIBE_FILTER_HZ, dt_s)
    for i in range(3):
        floor = s[VIBE_FLOOR + i] + a_floor * (accel[i] - s[VIBE_FLOOR + i])
        s[VIBE_FLOOR + i] = floor
        d = accel[i] - floor
        s[VIBE_MEAN_SQUARE + i] += a_vibe * (d * d - s[VIBE_MEAN_SQUARE + i])


@kernel
def sensor_step(s: np.ndarray, q: np.ndarray, q_end: np.ndarray, omega_b: np.ndarray,
                pos: np.ndarray, vel: np.ndarray, accel_ned: np.ndarray, z: np.ndarray,
                sp: np.ndarray, dt_s: float, gps_due: bool, thrust_ratio: float,
                out: np.ndarray) -> None:
    """One control period: write the sample row ``out`` and advance state ``s``.

    ``q`` and ``q_end`` the attitude (w, x, y, z; body FRD to NED) at the start and the
    end of the period, ``omega_b`` its mean body rate rad/s (the delta angle over
    ``dt_s``), ``pos`` and ``vel`` NED at its end, ``accel_ned`` its mean acceleration
    m/s^2 (the change of velocity over ``dt_s``: the accelerometer's specific force
    rotated with ``q`` then integrates to it exactly), ``z`` ``NORMALS_PER_STEP``
    standard normals, ``gps_due`` whether a fix is taken at the end, ``thrust_ratio``
    the period's thrust over the hover thrust (what vibration grows with).
    """
    for i in range(3):
        out[SAMPLE_GYRO + i] = omega_b[i] + s[i] + sp[S_GYRO_NOISE] * z[i]
    # specific force: (a - g) rotated into the body (conjugate rotation)
    fx, fy, fz = quat_rotate(q[0], -q[1], -q[2], -q[3], accel_ned[0], accel_ned[1],
                             accel_ned[2] - GRAVITY_M_S2)
    acc_sigma = sp[S_ACC_NOISE]
    if sp[S_ACC_VIBE] > 0.0:
        vibe = sp[S_ACC_VIBE] * max(thrust_ratio, 0.0)
        acc_sigma = math.sqrt(acc_sigma * acc_sigma + vibe * vibe)
    out[SAMPLE_ACCEL] = fx + s[3] + sp[S_ACC_OFFSET] + acc_sigma * z[6]
    out[SAMPLE_ACCEL + 1] = fy + s[4] + sp[S_ACC_OFFSET + 1] + acc_sigma * z[7]
    out[SAMPLE_ACCEL + 2] = fz + s[5] + sp[S_ACC_OFFSET + 2] + acc_sigma * z[8]
    vibration_monitor(s, out[SAMPLE_ACCEL:SAMPLE_ACCEL + 3], dt_s)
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
