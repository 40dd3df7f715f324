"""Sensor parameters: the IMU, GPS, barometer and compass a realistic flight samples.

Frozen dataclasses in SI units with the defaults of a small multirotor's parts (the docs'
sensing page names each part and source), packed into one float array for the kernels
(``pack_sensor_params``; the slots are the ``S_*`` constants).  Noise values are
standard deviations per sample at the control rate unless the name says otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class SensorParams:
    """Every sensor model's parameters (module docstring); ``check`` validates them."""

    # IMU (an ICM-42688-class MEMS part sampled at the control rate, 500 Hz)
    gyro_noise_rad_s: float = 0.0015
    gyro_bias_rad_s: float = 0.003          # turn-on bias, std per axis
    gyro_bias_walk_rad_s2: float = 2.0e-5   # bias random walk, rad/s per sqrt(s)
    accel_noise_m_s2: float = 0.02
    accel_bias_m_s2: float = 0.05           # turn-on bias, std per axis
    accel_bias_walk_m_s3: float = 2.0e-4    # bias random walk, m/s^2 per sqrt(s)
    # GPS (a u-blox M8/M9-class receiver)
    gps_enable: float = 1.0
    gps_rate_hz: float = 5.0
    gps_lag_s: float = 0.12
    gps_pos_std_h_m: float = 0.15           # slowly varying error, std, horizontal
    gps_pos_std_v_m: float = 0.25           # slowly varying error, std, vertical
    gps_pos_tau_s: float = 5.0              # correlation time of that error
    gps_pos_noise_m: float = 0.03           # white part, per fix
    gps_vel_noise_m_s: float = 0.05         # per fix, each axis
    gps_glitch_n_m: float = 0.0             # offset added to every fix (SIM_GPS1_GLTCH_*)
    gps_glitch_e_m: float = 0.0
    gps_glitch_d_m: float = 0.0
    gps_satellites: float = 14.0
    # Barometer (a BMP388/MS5611-class part)
    baro_noise_m: float = 0.05
    baro_drift_m_s: float = 0.002           # drift random walk, m per sqrt(s)
    # Compass
    mag_noise_gauss: float = 0.003
    mag_field_gauss: float = 0.5            # total field strength
    mag_inclination_rad: float = math.radians(60.0)
    mag_declination_rad: float = 0.0
    mag_offset_x_gauss: float = 0.0         # hard-iron offset, body axes
    mag_offset_y_gauss: float = 0.0
    mag_offset_z_gauss: float = 0.0
    # Appended after the first layout, so that every slot above keeps its index
    accel_offset_x_m_s2: float = 0.0        # fixed offset on the turn-on bias, body axes
    accel_offset_y_m_s2: float = 0.0        # (SIM_ACC1_BIAS_X/Y/Z)
    accel_offset_z_m_s2: float = 0.0
    accel_vibe_m_s2: float = 0.0            # vibration, rms per axis at hover thrust
    #                                         (grows with thrust; 0: none, as SITL's default)

    def check(self, where: str = "sensors") -> None:
        """ValueError naming ``where`` and the key of a non-finite value, a negative
        noise, a GPS rate that is not > 0 or a lag that is negative."""
        for f in fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v):
                raise ValueError(f"{where}: {f.name} must be finite, got {v}")
            signed = f.name.startswith(("gps_glitch", "mag_offset", "mag_declination",
                                        "mag_inclination", "accel_offset"))
            if not signed and v < 0:
                raise ValueError(f"{where}: {f.name} must be >= 0, got {v}")
        if self.gps_rate_hz <= 0:
            raise ValueError(f"{where}: gps_rate_hz must be > 0, got {self.gps_rate_hz}")


SENSOR_FIELDS = tuple(f.name for f in fields(SensorParams))
"""The packed order: slot ``i`` of ``pack_sensor_params`` is ``SENSOR_FIELDS[i]``."""
SENSOR_SLOT = {name: i for i, name in enumerate(SENSOR_FIELDS)}

S_GYRO_NOISE = SENSOR_SLOT["gyro_noise_rad_s"]
S_GYRO_BIAS = SENSOR_SLOT["gyro_bias_rad_s"]
S_GYRO_WALK = SENSOR_SLOT["gyro_bias_walk_rad_s2"]
S_ACC_NOISE = SENSOR_SLOT["accel_noise_m_s2"]
S_ACC_BIAS = SENSOR_SLOT["accel_bias_m_s2"]
S_ACC_WALK = SENSOR_SLOT["accel_bias_walk_m_s3"]
S_GPS_ENABLE = SENSOR_SLOT["gps_enable"]
S_GPS_RATE = SENSOR_SLOT["gps_rate_hz"]
S_GPS_LAG = SENSOR_SLOT["gps_lag_s"]
S_GPS_STD_H = SENSOR_SLOT["gps_pos_std_h_m"]
S_GPS_STD_V = SENSOR_SLOT["gps_pos_std_v_m"]
S_GPS_TAU = SENSOR_SLOT["gps_pos_tau_s"]
S_GPS_NOISE = SENSOR_SLOT["gps_pos_noise_m"]
S_GPS_VEL_NOISE = SENSOR_SLOT["gps_vel_noise_m_s"]
S_GPS_GLITCH = SENSOR_SLOT["gps_glitch_n_m"]          # n, e, d in three slots
S_GPS_SATS = SENSOR_SLOT["gps_satellites"]
S_BARO_NOISE = SENSOR_SLOT["baro_noise_m"]
S_BARO_DRIFT = SENSOR_SLOT["baro_drift_m_s"]
S_MAG_NOISE = SENSOR_SLOT["mag_noise_gauss"]
S_MAG_FIELD = SENSOR_SLOT["mag_field_gauss"]
S_MAG_INCL = SENSOR_SLOT["mag_inclination_rad"]
S_MAG_DECL = SENSOR_SLOT["mag_declination_rad"]
S_MAG_OFFSET = SENSOR_SLOT["mag_offset_x_gauss"]      # x, y, z in three slots
S_ACC_OFFSET = SENSOR_SLOT["accel_offset_x_m_s2"]     # x, y, z in three slots
S_ACC_VIBE = SENSOR_SLOT["accel_vibe_m_s2"]
SENSOR_PARAMS_SIZE = len(SENSOR_FIELDS)


def pack_sensor_params(p: SensorParams) -> np.ndarray:
    """The kernels' float64 array of ``p`` (``SENSOR_FIELDS`` order)."""
    return np.array([float(getattr(p, name)) for name in SENSOR_FIELDS])


SENSINGS = ("ideal", "realistic")
"""What a flight's controllers fly on: the true state, or these models and the filter."""


def sensing_params(name: str) -> SensorParams | None:
    """None for "ideal", the default ``SensorParams()`` for "realistic"; ValueError
    otherwise."""
    if name not in SENSINGS:
        raise ValueError(f"unknown sensing '{name}' (ideal or realistic)")
    return None if name == "ideal" else SensorParams()


def gps_lag_periods(p: SensorParams, control_dt_s: float) -> int:
    """The GPS lag in whole control periods (at least 1): how far the filter runs behind."""
    return max(1, int(round(p.gps_lag_s / control_dt_s)))


def gps_period_steps(p: SensorParams, control_dt_s: float) -> int:
    """Control periods between two GPS fixes (at least 1)."""
    return max(1, int(round(1.0 / (p.gps_rate_hz * control_dt_s))))
