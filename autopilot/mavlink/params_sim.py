"""ArduPilot SITL's sensor-fault parameters: SIM_GPS1_ENABLE and the GPS glitch
(SIM_GPS1_GLTCH_X/Y in degrees of latitude and longitude, Z in metres up, as SITL).

They act on the sensor models of a realistic flight (``--sensors realistic``); with ideal
sensing there is no GPS to switch off, and they are stored only.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.param_spec import ParamSpec
from autopilot.vehicle.vehicle import Vehicle
from sim.sensor_params import S_GPS_ENABLE, S_GPS_GLITCH

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT8 = mavlink2.MAV_PARAM_TYPE_INT8
M_PER_DEG_LAT = 111_320.0
"""Metres per degree of latitude (and of longitude at the equator)."""
GLITCH_DEG_MAX = 1.0


def specs() -> list[ParamSpec]:
    """SIM_GPS1_ENABLE and SIM_GPS1_GLTCH_X/Y/Z."""
    return [
        ParamSpec("SIM_GPS1_ENABLE", INT8, 1.0, 0.0, 1.0,
                  "simulated GPS 1: 0 off (no fixes), 1 on (realistic sensing only)"),
        ParamSpec("SIM_GPS1_GLTCH_X", REAL32, 0.0, -GLITCH_DEG_MAX, GLITCH_DEG_MAX,
                  "GPS glitch: latitude offset of every fix, deg"),
        ParamSpec("SIM_GPS1_GLTCH_Y", REAL32, 0.0, -GLITCH_DEG_MAX, GLITCH_DEG_MAX,
                  "GPS glitch: longitude offset of every fix, deg"),
        ParamSpec("SIM_GPS1_GLTCH_Z", REAL32, 0.0, -1000.0, 1000.0,
                  "GPS glitch: altitude offset of every fix, m"),
    ]


NAMES = frozenset(s.name for s in specs())


def apply(vehicle: Vehicle, name: str, value: float) -> bool:
    """True if ``name`` is one of these; carried into the sensor models if realistic."""
    if name not in NAMES:
        return False
    sensing = vehicle.flight.sensing
    if sensing is None:
        return True
    if name == "SIM_GPS1_ENABLE":
        sensing.sp[S_GPS_ENABLE] = 1.0 if value >= 0.5 else 0.0
    elif name == "SIM_GPS1_GLTCH_X":
        sensing.sp[S_GPS_GLITCH] = value * M_PER_DEG_LAT
    elif name == "SIM_GPS1_GLTCH_Y":
        lat = math.radians(vehicle.home.lat_deg)
        sensing.sp[S_GPS_GLITCH + 1] = value * M_PER_DEG_LAT * math.cos(lat)
    else:
        sensing.sp[S_GPS_GLITCH + 2] = -value
    return True
