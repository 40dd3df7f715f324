"""Messages from the sensor models of a realistic flight (I/O-free): GPS_RAW_INT from the
GPS the filter receives, RAW_IMU and SCALED_PRESSURE from the newest samples, SIMSTATE
(ArduPilot's) with the true state.

GPS_RAW_INT carries the newest fix the filter has been given (taken ``gps_lag_s`` ago):
3D fix, the model's satellites and accuracies (h_acc, v_acc, vel_acc in mm and mm/s from
its error spreads; HDOP/VDOP 0.8/1.2 as a clear sky's).  With the GPS off
(SIM_GPS1_ENABLE 0) it says NO_GPS with no position; on, before its first fix, NO_FIX.

VIBRATION levels are the accelerometer's, as AP_InertialSensor measures them on every
sample (``sim.sensor_models``' vibration monitor): per axis the square root of a 2 Hz
low-pass of the squared difference between the sample and its 5 Hz low-pass (m/s/s).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.flight.sensing import SensingState
from autopilot.mission.geo import deg_to_e7, local_to_global
from autopilot.mission.model import Home
from sim.sensor_models import (
    SAMPLE_ACCEL,
    SAMPLE_BARO,
    SAMPLE_GYRO,
    SAMPLE_MAG,
    VIBE_MEAN_SQUARE,
)
from sim.sensor_params import (
    S_GPS_ENABLE,
    S_GPS_NOISE,
    S_GPS_SATS,
    S_GPS_STD_H,
    S_GPS_STD_V,
    S_GPS_VEL_NOISE,
)

UINT16_MAX = 65535
HDOP_X100, VDOP_X100 = 80, 120


def gps_raw_int_sensed(mav: mavlink2.MAVLink, time_usec: int, s: SensingState,
                       home: Home) -> mavlink2.MAVLink_message:
    """GPS_RAW_INT of the GPS model (module docstring)."""
    fix = s.latest_fix()
    sp = s.sp
    if fix is None:
        kind = (mavlink2.GPS_FIX_TYPE_NO_GPS if sp[S_GPS_ENABLE] < 0.5
                else mavlink2.GPS_FIX_TYPE_NO_FIX)
        return mav.gps_raw_int_encode(time_usec, kind, 0, 0, 0, UINT16_MAX, UINT16_MAX, 0,
                                      UINT16_MAX, 0, 0, 0, 0, 0, 0, 0)
    (n, e, d), (vn, ve, _vd) = fix[0].tolist(), fix[1].tolist()
    lat, lon = local_to_global(n, e, home)
    alt_mm = int(round((home.alt_m - d) * 1000.0))
    speed = math.hypot(vn, ve)
    cog = int(round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100)) % 36000
    h_acc = int(round(1000.0 * math.hypot(sp[S_GPS_STD_H], sp[S_GPS_NOISE])))
    v_acc = int(round(1000.0 * math.hypot(sp[S_GPS_STD_V], sp[S_GPS_NOISE])))
    vel_acc = int(round(1000.0 * sp[S_GPS_VEL_NOISE]))
    return mav.gps_raw_int_encode(
        time_usec, mavlink2.GPS_FIX_TYPE_3D_FIX, deg_to_e7(lat), deg_to_e7(lon), alt_mm,
        HDOP_X100, VDOP_X100, int(round(speed * 100)), cog if speed > 0.05 else UINT16_MAX,
        int(sp[S_GPS_SATS]), alt_mm, h_acc, v_acc, vel_acc, 0, 0)


GRAVITY_M_S2 = 9.80665
SEA_LEVEL_HPA = 1013.25


def pressure_hpa(alt_amsl_m: float) -> float:
    """The standard atmosphere's pressure (hPa) at ``alt_amsl_m`` (m, troposphere)."""
    return SEA_LEVEL_HPA * (1.0 - 2.25577e-5 * alt_amsl_m) ** 5.25588


def _i16(v: float) -> int:
    return int(max(-32768, min(32767, round(v))))


def raw_imu(mav: mavlink2.MAVLink, time_usec: int,
            s: SensingState) -> mavlink2.MAVLink_message:
    """RAW_IMU of the newest IMU and compass sample: mG, mrad/s, mgauss, as ArduPilot."""
    r = s.latest_sample()
    acc = [_i16(v / GRAVITY_M_S2 * 1000.0) for v in r[SAMPLE_ACCEL:SAMPLE_ACCEL + 3]]
    gyro = [_i16(v * 1000.0) for v in r[SAMPLE_GYRO:SAMPLE_GYRO + 3]]
    mag = [_i16(v * 1000.0) for v in r[SAMPLE_MAG:SAMPLE_MAG + 3]]
    return mav.raw_imu_encode(time_usec, *acc, *gyro, *mag, 0, 2500)


def scaled_pressure(mav: mavlink2.MAVLink, time_boot_ms: int, s: SensingState,
                    home: Home) -> mavlink2.MAVLink_message:
    """SCALED_PRESSURE of the newest barometer sample (hPa; 25 degC)."""
    alt = float(s.latest_sample()[SAMPLE_BARO])
    return mav.scaled_pressure_encode(time_boot_ms, pressure_hpa(home.alt_m + alt), 0.0, 2500)


def vibration_levels(s: SensingState) -> tuple[float, float, float]:
    """VIBRATION x, y, z (m/s/s) of the accelerometer model (module docstring)."""
    ms = s.sstate[VIBE_MEAN_SQUARE:VIBE_MEAN_SQUARE + 3]
    x, y, z = (math.sqrt(max(float(v), 0.0)) for v in ms)
    return x, y, z


def simstate(mav: mavlink2.MAVLink, euler: tuple[float, float, float],
             accel_b: tuple[float, float, float], rates_b: tuple[float, float, float],
             pos_ned: tuple[float, float, float], home: Home) -> mavlink2.MAVLink_message:
    """SIMSTATE: the simulator's true attitude (rad), specific force (m/s/s, body),
    body rates (rad/s) and position (degE7), as ArduPilot SITL sends it."""
    lat, lon = local_to_global(pos_ned[0], pos_ned[1], home)
    return mav.simstate_encode(*euler, *accel_b, *rates_b, deg_to_e7(lat), deg_to_e7(lon))
