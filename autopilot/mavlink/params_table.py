"""The MAVLink parameter table: names (<= 16 chars) onto gains, settings and the sim.

Units follow ArduPilot where ArduPilot has the same parameter, so that QGroundControl's
and MAVProxy's ArduCopter metadata show them right: WPNAV_SPEED, WPNAV_SPEED_UP,
LAND_SPEED and WPNAV_RADIUS and RTL_ALT are in **cm/s and cm**; FS_GCS_ENABLE uses
ArduCopter's values (0 off, 4/5 land, any other non-zero value RTL); ARMING_CHECK 0
skips the pre-arm checks; timeouts are in seconds.  Gains are named
``<PREFIX>_<CH>_<TERM>`` from each registered controller's spec (``control.registry``:
e.g. ``PID_X_KP``, ``IBSM_ROLL_LAM``) with ``<CH>`` one of X, Y, Z, ROLL, PITCH, YAW;
``CTRL_TYPE`` takes the registry's numbers.

ArduPilot-compatible groups live in their own modules: ``params_shaping`` (ATC_*,
PSC_LEASH_*: the control settings array), ``params_battery`` (BATT_*: the battery
model), ``params_ardupilot`` (what QGroundControl's setup pages read: RC, compass, INS,
frame, flight modes, throttle failsafe, SYSID_THISMAV / MAV_SYSID) and ``params_fence``.

``param_specs`` builds the table with the vehicle's starting values as defaults;
``apply_param`` carries one change into the vehicle (the ParamServer's ``on_change``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.control import registry
from autopilot.control.gains import ControlSettings, Gains
from autopilot.control.layout import CHANNELS
from autopilot.mavlink import params_ardupilot, params_battery, params_shaping, params_sim
from autopilot.mavlink.param_spec import ParamSpec
from autopilot.mavlink.params_fence import apply_fence_param, fence_param_specs
from autopilot.vehicle.settings import VehicleSettings
from autopilot.vehicle.vehicle import Vehicle
from sim.sensor_params import SensorParams

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT8 = mavlink2.MAV_PARAM_TYPE_INT8
INT32 = mavlink2.MAV_PARAM_TYPE_INT32
GAIN_MAX = 10_000.0

# parameter -> (VehicleSettings field, scale from parameter units to SI)
SETTING_PARAMS: Mapping[str, tuple[str, float]] = {
    "WPNAV_SPEED": ("cruise_speed_m_s", 0.01),
    "WPNAV_RADIUS": ("acceptance_radius_m", 0.01),
    "WPNAV_SPEED_UP": ("climb_speed_m_s", 0.01),
    "LAND_SPEED": ("descent_speed_m_s", 0.01),
    "RTL_ALT": ("rtl_alt_m", 0.01),
    "RTL_LOIT_TIME": ("rtl_loiter_s", 0.001),
    "FS_GCS_ENABLE": ("fs_gcs_enable", 1.0),
    "FS_GCS_TIMEOUT": ("fs_gcs_timeout_s", 1.0),
    "DISARM_DELAY": ("disarm_delay_s", 1.0),
    "GUID_TIMEOUT": ("target_timeout_s", 1.0),
    "ARMING_CHECK": ("arming_check", 1.0),
    "FS_EKF_THRESH": ("fs_ekf_thresh", 1.0),
    "FS_EKF_ACTION": ("fs_ekf_action", 1.0),
}
WIND_SPEED = "SIM_WIND_SPD"
WIND_DIR = "SIM_WIND_DIR"
CTRL_TYPE = "CTRL_TYPE"


def gain_name(controller: str, channel: str, term: str) -> str:
    """MAVLink name of one gain, e.g. ``PID_X_KP``, ``IBSM_ROLL_LAM``."""
    s = registry.spec(controller)
    return f"{s.param_prefix}_{channel.upper()}_{s.param_terms[term]}"


def gain_names() -> dict[str, tuple[str, str, str]]:
    """Every gain parameter name -> (controller, channel, term)."""
    return {gain_name(c, ch, t): (c, ch, t)
            for c in registry.names() for ch in CHANNELS for t in registry.spec(c).terms}


def param_specs(gains: Mapping[str, Gains], controller: str,
                settings: VehicleSettings | None = None, wind_m_s: float = 0.0,
                wind_from_deg: float = 0.0, sysid: int = 1,
                control: ControlSettings | None = None,
                sensors: SensorParams | None = None) -> tuple[ParamSpec, ...]:
    """The whole table; defaults are the given starting gains, controller and settings
    (``control``: the flight's control settings; ``sysid``: the running system id)."""
    s = settings or VehicleSettings()
    specs: list[ParamSpec] = [
        ParamSpec(CTRL_TYPE, INT8, float(registry.spec(controller).ctrl_type), 0,
                  len(registry.CONTROLLERS) - 1,
                  "active controller: " + ", ".join(f"{c.ctrl_type} {c.label}"
                                                    for c in registry.CONTROLLERS)
                  + " (switchable in flight)"),
    ]
    for name, (c, ch, t) in gain_names().items():
        v = float(gains[c].get(ch, t))
        specs.append(ParamSpec(name, REAL32, v, 0.0, max(GAIN_MAX, v),
                               f"{registry.spec(c).label} {ch} {t} gain, "
                               f"{registry.spec(c).units[t]}"))

    def setting(name: str, ptype: int, lo: float, hi: float, text: str) -> ParamSpec:
        field, scale = SETTING_PARAMS[name]
        value = getattr(s, field) / scale
        value = float(round(value)) if ptype != REAL32 else float(f"{value:.6g}")
        return ParamSpec(name, ptype, min(max(value, lo), hi), lo, hi, text)

    specs += [
        setting("WPNAV_SPEED", REAL32, 10.0, 2000.0, "cruise speed on mission legs, cm/s"),
        setting("WPNAV_RADIUS", REAL32, 1.0, 1000.0, "waypoint acceptance radius, cm"),
        setting("WPNAV_SPEED_UP", REAL32, 10.0, 1000.0, "climb speed (takeoff, RTL), cm/s"),
        setting("LAND_SPEED", REAL32, 10.0, 200.0, "landing descent speed, cm/s"),
        setting("RTL_ALT", REAL32, 100.0, 10000.0, "lowest altitude for RTL's return, cm"),
        setting("RTL_LOIT_TIME", INT32, 0, 60000,
                "RTL's hold above its destination before the descent, ms"),
        setting("FS_GCS_ENABLE", INT8, 0, 6,
                "GCS heartbeat failsafe in GUIDED: 0 off, 4/5 LAND, 6 AUTO_RTL (RTL "
                "without a landing sequence), other RTL"),
        setting("FS_GCS_TIMEOUT", REAL32, 1.0, 120.0,
                "GCS heartbeat age (link s) that triggers the failsafe"),
        setting("DISARM_DELAY", INT8, 0, 127,
                "armed on the ground without takeoff: auto-disarm after s (0 never)"),
        setting("GUID_TIMEOUT", REAL32, 0.1, 10.0,
                "guided target age (link s) after which the vehicle holds position"),
        setting("ARMING_CHECK", INT32, 0, 2**24 - 1,
                "pre-arm checks: 0 none, any other value all (ArduPilot's bitmask)"),
        setting("FS_EKF_THRESH", REAL32, 0.0, 1.0,
                "EKF failsafe variance threshold (0 off; realistic sensing)"),
        setting("FS_EKF_ACTION", INT8, 0, 3,
                "EKF failsafe action: 0 report only, 1/2/3 land"),
        ParamSpec(WIND_SPEED, REAL32, float(f"{wind_m_s:.6g}"), 0.0, max(40.0, wind_m_s),
                  "simulated mean wind speed, m/s (gusts 30 %)"),
        ParamSpec(WIND_DIR, REAL32, float(f"{wind_from_deg % 360.0:.6g}"), 0.0, 360.0,
                  "direction the simulated wind blows from, deg (0 north)"),
    ]
    specs += fence_param_specs()
    specs += (params_shaping.specs(control) + params_battery.specs(s.battery)
              + params_ardupilot.specs(sysid) + params_sim.specs(sensors))
    return tuple(specs)


def apply_param(vehicle: Vehicle, name: str, value: float, values: Mapping[str, float]
                ) -> None:
    """Carry parameter ``name`` = ``value`` into the vehicle.

    ``values`` is the whole current table (wind speed and direction act together).
    Raises ValueError for a value the vehicle cannot take (the change is then vetoed).
    """
    if not math.isfinite(value):
        raise ValueError(f"{name}: value must be finite")
    if name == CTRL_TYPE:
        vehicle.set_controller(registry.spec_by_type(int(value)).name)
        return
    gains = gain_names()
    if name in gains:
        c, ch, t = gains[name]
        vehicle.flight.set_gains(vehicle.flight.gains[c].replace(ch, t, value))
        return
    if name in SETTING_PARAMS:
        field, scale = SETTING_PARAMS[name]
        current = getattr(vehicle.settings, field)
        new = int(value) if isinstance(current, int) else value * scale
        vehicle.apply_settings(replace(vehicle.settings, **{field: new}))
        return
    if name in (WIND_SPEED, WIND_DIR):
        speed = value if name == WIND_SPEED else values.get(WIND_SPEED, 0.0)
        direction = value if name == WIND_DIR else values.get(WIND_DIR, 0.0)
        vehicle.set_wind(float(speed), float(direction))
        return
    if apply_fence_param(vehicle, name, value):
        return
    if any(m.apply(vehicle, name, value)
           for m in (params_shaping, params_battery, params_ardupilot, params_sim)):
        return
    raise ValueError(f"unknown parameter {name}")


def apply_all(vehicle: Vehicle, values: Mapping[str, float],
              specs: tuple[ParamSpec, ...]) -> None:
    """Apply the values that differ from the table's defaults (at start-up).

    The defaults were taken from the vehicle, so the rest is in place already (and a
    wind set by ``--sim-params`` is not replaced by SIM_WIND_SPD 0).
    """
    for spec in specs:
        value = values.get(spec.name, spec.default)
        if value != spec.default:
            apply_param(vehicle, spec.name, value, values)
