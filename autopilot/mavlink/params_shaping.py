"""Attitude shaping and position leash settings under ArduPilot's names and units.

They map onto the flight's ``ControlSettings`` (SI) and from there onto the control
settings array the kernels fly (``control.layout``), repacked on every change:

=================  ==========  ====================================  ==================
parameter          units       ``ControlSettings`` field (SI)        settings array
=================  ==========  ====================================  ==================
ATC_INPUT_TC       s           tilt_input_tc_s (s)                   C_TILT_TC
ATC_ACCEL_R_MAX    cdeg/s/s    tilt_accel_max_rad_s2 (rad/s/s)       C_TILT_ACC_MAX
ATC_ACCEL_P_MAX    cdeg/s/s    (same as ATC_ACCEL_R_MAX)             C_TILT_ACC_MAX
ATC_RATE_R_MAX     deg/s       tilt_rate_max_rad_s (rad/s)           C_TILT_RATE_MAX
ATC_RATE_P_MAX     deg/s       (same as ATC_RATE_R_MAX)              C_TILT_RATE_MAX
PSC_LEASH_XY       cm          leash_xy_m (m)                        C_LEASH_XY
PSC_LEASH_Z        cm          leash_z_m (m)                         C_LEASH_Z
LAND_IDLE_THR      fraction    ground_idle_thrust_fraction           C_GROUND_IDLE
=================  ==========  ====================================  ==================

The shaping (``control.common.shape_tilt``) is ArduPilot's attitude input shaping, so
ATC_INPUT_TC (ArduPilot's default 0.15 s), ATC_ACCEL_R_MAX / _P_MAX (0 turns the
shaping off, as in ArduPilot; its default is 110000 cdeg/s/s) and ATC_RATE_R_MAX /
_P_MAX (0: no rate limit, as in ArduPilot, whose default that is) mean what they mean
there.  One limit serves roll and pitch here, so the _R_ and _P_ names are one value
under two names (setting one sets both, ``ParamSpec.same_as``).  ArduPilot has no
leash parameter: its position controller's leash was a length it derived from the
speed and acceleration limits and PSC_POSXY_P.  PSC_LEASH_XY / PSC_LEASH_Z are this
vehicle's own names in ArduPilot's position-controller group and units (cm; 0 off).
The defaults are the flight's own settings, so an unchanged table changes nothing.
The ground-idle threshold (``C_GROUND_IDLE``: resting on the ground and asking for less
than this fraction of the hover thrust, the rotors spool down and the integrators
reset, as after ArduCopter's land detector trips) has no ArduPilot counterpart either
(ArduCopter's land detector has no threshold parameter; MOT_SPIN_ARM / MOT_SPIN_MIN are
motor outputs): LAND_IDLE_THR is this vehicle's own name in ArduCopter's LAND_ group.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.control.gains import ControlSettings, pack_control_settings
from autopilot.flight.flight import Flight
from autopilot.mavlink.param_spec import ParamSpec
from autopilot.vehicle.vehicle import Vehicle

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
CDEG_PER_RAD = 100.0 * 180.0 / math.pi
DEG_PER_RAD = 180.0 / math.pi
RATE_NO_LIMIT_RAD_S = 1.0e6
"""What ATC_RATE_R_MAX 0 (no limit) packs as: far beyond any rate the shaping reaches."""

# parameter -> (ControlSettings field, SI -> parameter units, SI from a parameter value)
_Map = tuple[str, Callable[[float], float], Callable[[float], float]]


def _rate_from(v: float) -> float:
    return RATE_NO_LIMIT_RAD_S if v == 0.0 else v / DEG_PER_RAD


def _rate_to(v: float) -> float:
    return 0.0 if v >= RATE_NO_LIMIT_RAD_S else v * DEG_PER_RAD


FIELDS: Mapping[str, _Map] = {
    "ATC_INPUT_TC": ("tilt_input_tc_s", lambda v: v, lambda v: v),
    "ATC_ACCEL_R_MAX": ("tilt_accel_max_rad_s2", lambda v: v * CDEG_PER_RAD,
                        lambda v: v / CDEG_PER_RAD),
    "ATC_ACCEL_P_MAX": ("tilt_accel_max_rad_s2", lambda v: v * CDEG_PER_RAD,
                        lambda v: v / CDEG_PER_RAD),
    "ATC_RATE_R_MAX": ("tilt_rate_max_rad_s", _rate_to, _rate_from),
    "ATC_RATE_P_MAX": ("tilt_rate_max_rad_s", _rate_to, _rate_from),
    "PSC_LEASH_XY": ("leash_xy_m", lambda v: v * 100.0, lambda v: v / 100.0),
    "PSC_LEASH_Z": ("leash_z_m", lambda v: v * 100.0, lambda v: v / 100.0),
    "LAND_IDLE_THR": ("ground_idle_thrust_fraction", lambda v: v, lambda v: v),
}
# name -> (minimum, maximum, description, same_as)
_TABLE: Mapping[str, tuple[float, float, str, str]] = {
    "ATC_INPUT_TC": (0.01, 1.0, "attitude input shaping time constant, s", ""),
    "ATC_ACCEL_R_MAX": (0.0, 180000.0, "roll/pitch target acceleration limit, cdeg/s/s "
                        "(0 no shaping)", ""),
    "ATC_ACCEL_P_MAX": (0.0, 180000.0, "roll/pitch target acceleration limit, cdeg/s/s "
                        "(0 no shaping; same as ATC_ACCEL_R_MAX)", "ATC_ACCEL_R_MAX"),
    "ATC_RATE_R_MAX": (0.0, 1080.0, "roll/pitch target rate limit, deg/s (0 none)", ""),
    "ATC_RATE_P_MAX": (0.0, 1080.0, "roll/pitch target rate limit, deg/s (0 none; "
                       "same as ATC_RATE_R_MAX)", "ATC_RATE_R_MAX"),
    "PSC_LEASH_XY": (0.0, 10000.0, "horizontal position error limit (leash), cm (0 off)",
                     ""),
    "PSC_LEASH_Z": (0.0, 10000.0, "vertical position error limit (leash), cm (0 off)", ""),
    "LAND_IDLE_THR": (0.0, 1.0, "on the ground, rotors idle below this fraction of the "
                      "hover thrust (0 never)", ""),
}


def specs(control: ControlSettings | None = None) -> list[ParamSpec]:
    """The table, defaults from ``control`` (the flight's settings) in these units."""
    c = control or ControlSettings()
    out = []
    for name, (lo, hi, text, same_as) in _TABLE.items():
        field, to_param, _ = FIELDS[name]
        value = float(f"{to_param(getattr(c, field)):.6g}")
        out.append(ParamSpec(name, REAL32, min(max(value, lo), hi), lo, hi, text,
                             same_as=same_as))
    return out


NAMES = frozenset(FIELDS)


def set_control_settings(flight: Flight, settings: ControlSettings) -> None:
    """Fly ``settings`` from now on: repack the flight's control settings array in place."""
    flight.cs[:] = pack_control_settings(flight.params, settings, flight.plant)
    flight.settings = settings


def apply(vehicle: Vehicle, name: str, value: float) -> bool:
    """True if ``name`` is one of these; carries it into the flight (ValueError if the
    control settings refuse it)."""
    if name not in NAMES:
        return False
    field, _, from_param = FIELDS[name]
    flight = vehicle.flight
    set_control_settings(flight, replace(flight.settings, **{field: from_param(value)}))
    return True
