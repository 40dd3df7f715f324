"""ArduPilot SITL's sensor parameters (SIM_*), in SITL's names and units, on the sensor
models of a realistic flight (``--sensors realistic``).

- SIM_GPS1_ENABLE and the glitch SIM_GPS1_GLTCH_X/Y (degrees of latitude and longitude)
  and Z (metres up), as SITL's.
- Noises: SIM_ACC1_RND (m/s/s), SIM_GYR1_RND (deg/s), SIM_BARO_RND (m), per sample.  In
  SITL the first two scale the motor vibration; here they are the sensors' white noise
  (the vibration is the sensors file's ``accel_vibe_m_s2``, docs' sensing page).
- Offsets: SIM_ACC1_BIAS_X/Y/Z (m/s/s, on top of the turn-on bias), SIM_MAG1_OFS_X/Y/Z
  (mGauss, the compass's hard-iron offset).
- GPS timing: SIM_GPS1_HZ acts at once; SIM_GPS1_LAG_MS sizes the buffer the filter runs
  behind by, so it takes effect at the next start, as an ArduPilot parameter that needs
  a reboot: set before the first period (from ``--params`` at start-up) it is in effect,
  later it is stored and a STATUSTEXT says so.

Defaults are the models' (``SensorParams``), in these units; ranges are this vehicle's
(SITL gives none).  With ideal sensing there are no sensor models, and they are stored
only.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.param_spec import ParamSpec
from autopilot.vehicle.vehicle import Vehicle
from sim.sensor_params import (
    S_ACC_NOISE,
    S_ACC_OFFSET,
    S_BARO_NOISE,
    S_GPS_ENABLE,
    S_GPS_GLITCH,
    S_GYRO_NOISE,
    S_MAG_OFFSET,
    SensorParams,
)

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT8 = mavlink2.MAV_PARAM_TYPE_INT8
INT16 = mavlink2.MAV_PARAM_TYPE_INT16
M_PER_DEG_LAT = 111_320.0
"""Metres per degree of latitude (and of longitude at the equator)."""
GLITCH_DEG_MAX = 1.0
MGAUSS_PER_GAUSS = 1000.0
MS_PER_S = 1000.0
LAG_TEXT = "SIM_GPS1_LAG_MS: takes effect at the next start"
"""STATUSTEXT (info) of a lag change once the flight has begun."""

# name -> (sp slot, factor from the parameter's unit to the model's SI unit)
SCALED: dict[str, tuple[int, float]] = {
    "SIM_ACC1_RND": (S_ACC_NOISE, 1.0),
    "SIM_GYR1_RND": (S_GYRO_NOISE, math.pi / 180.0),
    "SIM_BARO_RND": (S_BARO_NOISE, 1.0),
    "SIM_ACC1_BIAS_X": (S_ACC_OFFSET, 1.0),
    "SIM_ACC1_BIAS_Y": (S_ACC_OFFSET + 1, 1.0),
    "SIM_ACC1_BIAS_Z": (S_ACC_OFFSET + 2, 1.0),
    "SIM_MAG1_OFS_X": (S_MAG_OFFSET, 1.0 / MGAUSS_PER_GAUSS),
    "SIM_MAG1_OFS_Y": (S_MAG_OFFSET + 1, 1.0 / MGAUSS_PER_GAUSS),
    "SIM_MAG1_OFS_Z": (S_MAG_OFFSET + 2, 1.0 / MGAUSS_PER_GAUSS),
}


def _real(name: str, value: float, lo: float, hi: float, text: str) -> ParamSpec:
    """A REAL32 parameter whose default is ``value`` (6 digits), the range widened to hold
    it (a sensors file may set a value beyond this vehicle's range)."""
    v = float(f"{value:.6g}")
    return ParamSpec(name, REAL32, v, min(lo, v), max(hi, v), text)


def specs(sensors: SensorParams | None = None) -> list[ParamSpec]:
    """Every SIM_ sensor parameter, defaults from ``sensors`` (the models' defaults if
    None) in the parameters' units."""
    s = sensors or SensorParams()
    axes = "XYZ"
    hz = float(min(max(round(s.gps_rate_hz), 1), 127))
    lag_ms = float(min(round(s.gps_lag_s * MS_PER_S), 32767))
    out = [
        ParamSpec("SIM_GPS1_ENABLE", INT8, 1.0 if s.gps_enable >= 0.5 else 0.0, 0.0, 1.0,
                  "simulated GPS 1: 0 off (no fixes), 1 on (realistic sensing only)"),
        ParamSpec("SIM_GPS1_GLTCH_X", REAL32, 0.0, -GLITCH_DEG_MAX, GLITCH_DEG_MAX,
                  "GPS glitch: latitude offset of every fix, deg"),
        ParamSpec("SIM_GPS1_GLTCH_Y", REAL32, 0.0, -GLITCH_DEG_MAX, GLITCH_DEG_MAX,
                  "GPS glitch: longitude offset of every fix, deg"),
        ParamSpec("SIM_GPS1_GLTCH_Z", REAL32, 0.0, -1000.0, 1000.0,
                  "GPS glitch: altitude offset of every fix, m"),
        ParamSpec("SIM_GPS1_HZ", INT8, hz, 1.0, max(50.0, hz), "GPS fixes per second, Hz"),
        ParamSpec("SIM_GPS1_LAG_MS", INT16, lag_ms, 0.0, max(1000.0, lag_ms),
                  "GPS lag, ms (takes effect at the next start)"),
        _real("SIM_ACC1_RND", s.accel_noise_m_s2, 0.0, 10.0,
              "accelerometer white noise, m/s/s per sample"),
        _real("SIM_GYR1_RND", math.degrees(s.gyro_noise_rad_s), 0.0, 10.0,
              "gyro white noise, deg/s per sample"),
        _real("SIM_BARO_RND", s.baro_noise_m, 0.0, 10.0,
              "barometer white noise, m per sample"),
    ]
    acc = (s.accel_offset_x_m_s2, s.accel_offset_y_m_s2, s.accel_offset_z_m_s2)
    mag = (s.mag_offset_x_gauss, s.mag_offset_y_gauss, s.mag_offset_z_gauss)
    out += [_real(f"SIM_ACC1_BIAS_{a}", v, -5.0, 5.0,
                  f"accelerometer {a} offset on its turn-on bias, m/s/s")
            for a, v in zip(axes, acc, strict=True)]
    out += [_real(f"SIM_MAG1_OFS_{a}", v * MGAUSS_PER_GAUSS, -2000.0, 2000.0,
                  f"compass {a} hard-iron offset, mGauss")
            for a, v in zip(axes, mag, strict=True)]
    return out


NAMES = frozenset(s.name for s in specs())


def apply(vehicle: Vehicle, name: str, value: float) -> bool:
    """True if ``name`` is one of these; carried into the sensor models if realistic."""
    if name not in NAMES:
        return False
    sensing = vehicle.flight.sensing
    if sensing is None:
        return True
    if name in SCALED:
        slot, factor = SCALED[name]
        sensing.sp[slot] = value * factor
    elif name == "SIM_GPS1_ENABLE":
        sensing.sp[S_GPS_ENABLE] = 1.0 if value >= 0.5 else 0.0
    elif name == "SIM_GPS1_GLTCH_X":
        sensing.sp[S_GPS_GLITCH] = value * M_PER_DEG_LAT
    elif name == "SIM_GPS1_GLTCH_Y":
        lat = math.radians(vehicle.home.lat_deg)
        sensing.sp[S_GPS_GLITCH + 1] = value * M_PER_DEG_LAT * math.cos(lat)
    elif name == "SIM_GPS1_GLTCH_Z":
        sensing.sp[S_GPS_GLITCH + 2] = -value
    elif name == "SIM_GPS1_HZ":
        sensing.set_gps_rate(value)
    elif not sensing.set_gps_lag(value / MS_PER_S):
        vehicle.say(LAG_TEXT)
    return True
