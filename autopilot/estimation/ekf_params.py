"""The filter's settings: the noises it assumes, its innovation gates and its start.

By default the filter assumes the sensor models' own noise (``matched_ekf_params``),
inflated by ``PROCESS_MARGIN`` on the IMU for what the strapdown step leaves out; the
gates are ArduPilot EKF3's defaults (EK3_POS_I_GATE, EK3_VEL_I_GATE, EK3_HGT_I_GATE
5 sigma, EK3_MAG_I_GATE 3 sigma).  Packed for the kernels by ``pack_ekf_params`` (the
``E_*`` slots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from sim.sensor_params import SensorParams

PROCESS_MARGIN = 1.2
"""IMU noise the filter assumes, over the sensor's (strapdown and linearisation error)."""


@dataclass(frozen=True)
class EkfParams:
    """Noises (standard deviations, units as named), gates (sigma) and initial spreads."""

    gyro_noise_rad_s: float
    accel_noise_m_s2: float
    gyro_bias_walk_rad_s2: float
    accel_bias_walk_m_s3: float
    gps_pos_std_h_m: float
    gps_pos_std_v_m: float
    gps_pos_tau_s: float
    gps_pos_noise_m: float
    gps_vel_noise_m_s: float
    baro_noise_m: float
    baro_drift_m_s: float
    mag_noise_gauss: float
    pos_gate_sigma: float = 5.0
    vel_gate_sigma: float = 5.0
    hgt_gate_sigma: float = 5.0
    mag_gate_sigma: float = 3.0
    baro_every: float = 5.0         # fuse the barometer every N control periods
    mag_every: float = 10.0         # and the compass heading
    init_pos_m: float = 5.0         # initial standard deviations
    init_vel_m_s: float = 1.0
    init_tilt_rad: float = math.radians(10.0)
    init_yaw_rad: float = math.radians(30.0)
    init_gyro_bias_rad_s: float = 0.01
    init_accel_bias_m_s2: float = 0.2
    init_baro_bias_m: float = 1.0


def matched_ekf_params(s: SensorParams) -> EkfParams:
    """The filter for sensors ``s``: their noises, the IMU's times ``PROCESS_MARGIN``;
    the accelerometer's with its vibration at hover (``accel_vibe_m_s2``), if any."""
    return EkfParams(
        gyro_noise_rad_s=PROCESS_MARGIN * s.gyro_noise_rad_s,
        accel_noise_m_s2=PROCESS_MARGIN * (s.accel_noise_m_s2 if s.accel_vibe_m_s2 == 0.0
                                           else math.hypot(s.accel_noise_m_s2,
                                                           s.accel_vibe_m_s2)),
        gyro_bias_walk_rad_s2=PROCESS_MARGIN * s.gyro_bias_walk_rad_s2,
        accel_bias_walk_m_s3=PROCESS_MARGIN * s.accel_bias_walk_m_s3,
        gps_pos_std_h_m=s.gps_pos_std_h_m, gps_pos_std_v_m=s.gps_pos_std_v_m,
        gps_pos_tau_s=s.gps_pos_tau_s, gps_pos_noise_m=max(s.gps_pos_noise_m, 1e-3),
        gps_vel_noise_m_s=max(s.gps_vel_noise_m_s, 1e-3),
        baro_noise_m=max(s.baro_noise_m, 1e-3), baro_drift_m_s=s.baro_drift_m_s,
        mag_noise_gauss=max(s.mag_noise_gauss, 1e-4))


EKF_FIELDS = tuple(f.name for f in fields(EkfParams))
EKF_SLOT = {name: i for i, name in enumerate(EKF_FIELDS)}
E_GYRO_NOISE = EKF_SLOT["gyro_noise_rad_s"]
E_ACC_NOISE = EKF_SLOT["accel_noise_m_s2"]
E_GYRO_WALK = EKF_SLOT["gyro_bias_walk_rad_s2"]
E_ACC_WALK = EKF_SLOT["accel_bias_walk_m_s3"]
E_GPS_STD_H = EKF_SLOT["gps_pos_std_h_m"]
E_GPS_STD_V = EKF_SLOT["gps_pos_std_v_m"]
E_GPS_TAU = EKF_SLOT["gps_pos_tau_s"]
E_GPS_NOISE = EKF_SLOT["gps_pos_noise_m"]
E_GPS_VEL_NOISE = EKF_SLOT["gps_vel_noise_m_s"]
E_BARO_NOISE = EKF_SLOT["baro_noise_m"]
E_BARO_DRIFT = EKF_SLOT["baro_drift_m_s"]
E_MAG_NOISE = EKF_SLOT["mag_noise_gauss"]
E_POS_GATE = EKF_SLOT["pos_gate_sigma"]
E_VEL_GATE = EKF_SLOT["vel_gate_sigma"]
E_HGT_GATE = EKF_SLOT["hgt_gate_sigma"]
E_MAG_GATE = EKF_SLOT["mag_gate_sigma"]
E_BARO_EVERY = EKF_SLOT["baro_every"]
E_MAG_EVERY = EKF_SLOT["mag_every"]
E_INIT = EKF_SLOT["init_pos_m"]           # the seven initial spreads, in field order
EKF_PARAMS_SIZE = len(EKF_FIELDS)


def pack_ekf_params(p: EkfParams) -> np.ndarray:
    """The kernels' float64 array of ``p`` (``EKF_FIELDS`` order)."""
    return np.array([float(getattr(p, name)) for name in EKF_FIELDS])
