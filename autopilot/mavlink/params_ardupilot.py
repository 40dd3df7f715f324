"""ArduCopter parameters that QGroundControl's ArduPilot setup pages read (stored only).

QGroundControl reads these on connect and on its setup pages; a missing one makes it
say "Parameters are missing from firmware" and count the component as needing setup.
Names, units and ranges are ArduCopter's; the values are ArduCopter's defaults except
where QGroundControl's setup checks need a calibrated vehicle (marked below):

- Radio, as QGroundControl's APM radio component checks: every RCMAP_ROLL / _PITCH /
  _YAW / _THROTTLE above 0, and at least one mapped channel's RCn_MIN, RCn_MAX or
  RCn_TRIM away from the uncalibrated 1100 / 1900 / 1500 us.  Ours are calibrated to
  the simulated RC input (``telemetry.RC_IDLE_PWM``): 1000..2000 us, trims at centre,
  throttle (RC3) trim at its low end.  RCn_REVERSED, RCn_DZ and RCn_OPTION are what its
  radio calibration and RC mapping read.
- Sensors, as QGroundControl's APM sensors component checks: the accelerometers count
  as calibrated when INS_ACCOFFS_X/Y/Z are not all 0; each compass with a non-zero
  COMPASS_DEV_ID* and COMPASS_USE* needs all three COMPASS_OFS* offsets non-zero.  The
  simulation's sensors are ideal, so these offsets are nominal calibration results that
  nothing applies; the device ids are non-zero (three compasses fitted, internal).
- Frame, as QGroundControl's APM airframe component checks: FRAME_CLASS not 0
  (ArduCopter's default 0 is "undefined"); ours is 7, ArduCopter's Tri, and takes no
  other value.  FRAME_TYPE is ignored by ArduCopter for a Tri.
- Flight modes page: FLTMODE1..6 (ArduCopter mode numbers) and FLTMODE_CH; there is no
  RC flight-mode switch here, so they are stored only.
- Safety page: FS_THR_ENABLE, FS_THR_VALUE (PWM) and FS_OPTIONS (bitmask).  The
  simulated RC input never loses signal, so the throttle failsafe cannot trigger.
  RTL_ALT_FINAL is fixed at 0 (RTL always lands); RTL_LOIT_TIME is a real setting
  (``params_table``).
- SYSID_THISMAV and its newer name MAV_SYSID: one value under two names (setting one
  sets both).  As in ArduPilot it takes effect at the next start: the running vehicle
  keeps its id, ``autopilot run --params FILE`` starts with the saved one unless
  ``--sysid`` is given.  Its default is the id the vehicle runs with.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.param_spec import ParamSpec
from autopilot.vehicle.vehicle import Vehicle

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT8 = mavlink2.MAV_PARAM_TYPE_INT8
INT16 = mavlink2.MAV_PARAM_TYPE_INT16
INT32 = mavlink2.MAV_PARAM_TYPE_INT32

RC_CHANNELS = 8
RCMAP = {"RCMAP_ROLL": 1, "RCMAP_PITCH": 2, "RCMAP_THROTTLE": 3, "RCMAP_YAW": 4}
"""ArduCopter's default stick mapping (AETR)."""
RC_MIN_US, RC_MAX_US, RC_TRIM_US = 1000, 2000, 1500
"""Our calibrated RC range (ArduCopter's uncalibrated defaults are 1100 / 1900 / 1500)."""
RC_THROTTLE_TRIM_US = 1000
RC_DEAD_ZONE_US = {1: 20, 2: 20, 3: 30, 4: 20}
"""ArduCopter's default dead zones of the roll, pitch, throttle and yaw channels (us)."""
COMPASS_DEV_IDS = (97539, 131874, 263178)
"""Non-zero device ids: three compasses fitted (0 would mean none)."""
COMPASS_OFFSETS_MGAUSS = ((5.0, 13.0, -18.0), (5.0, 13.0, -18.0), (5.0, 13.0, -18.0))
ACCEL_OFFSETS_M_S2 = ((0.012, -0.008, 0.021), (0.010, -0.006, 0.018))
"""INS_ACCOFFS_* and INS_ACC2OFFS_* (m/s/s): nominal, non-zero as after a calibration."""
FRAME_CLASS_TRI = 7
FLTMODE_DEFAULT = 0  # ArduCopter's FLTMODE1..6 default: Stabilize
SYSID_NAMES = ("SYSID_THISMAV", "MAV_SYSID")
AXES = ("X", "Y", "Z")


def _int(name: str, default: int, lo: int, hi: int, text: str, ptype: int = INT8) -> ParamSpec:
    return ParamSpec(name, ptype, float(default), float(lo), float(hi), text)


def _real(name: str, default: float, lo: float, hi: float, text: str) -> ParamSpec:
    return ParamSpec(name, REAL32, float(default), float(lo), float(hi), text)


def radio_specs() -> list[ParamSpec]:
    """RCMAP_* and RC1..RC8 _MIN/_MAX/_TRIM/_REVERSED/_DZ/_OPTION."""
    out = [_int(n, ch, 1, 16, f"RC input channel of {n[6:].lower()}")
           for n, ch in RCMAP.items()]
    for ch in range(1, RC_CHANNELS + 1):
        trim = RC_THROTTLE_TRIM_US if ch == RCMAP["RCMAP_THROTTLE"] else RC_TRIM_US
        out += [
            _int(f"RC{ch}_MIN", RC_MIN_US, 800, 2200, f"RC{ch} lowest PWM, us", INT16),
            _int(f"RC{ch}_TRIM", trim, 800, 2200, f"RC{ch} centre PWM, us", INT16),
            _int(f"RC{ch}_MAX", RC_MAX_US, 800, 2200, f"RC{ch} highest PWM, us", INT16),
            _int(f"RC{ch}_REVERSED", 0, 0, 1, f"RC{ch} reversed: 0 normal, 1 reversed"),
            _int(f"RC{ch}_DZ", RC_DEAD_ZONE_US.get(ch, 0), 0, 200,
                 f"RC{ch} dead zone, us", INT16),
            _int(f"RC{ch}_OPTION", 0, 0, 32767,
                 f"RC{ch} auxiliary function (ArduPilot's RCx_OPTION; stored only)", INT16),
        ]
    return out


def sensor_specs() -> list[ParamSpec]:
    """COMPASS_*, INS_* and AHRS_ORIENTATION."""
    out: list[ParamSpec] = []
    for i, (dev, ofs) in enumerate(zip(COMPASS_DEV_IDS, COMPASS_OFFSETS_MGAUSS, strict=True)):
        k = "" if i == 0 else str(i + 1)
        out.append(_int(f"COMPASS_DEV_ID{k}", dev, 0, 2**24, f"compass {i + 1} device id "
                        "(0 none)", INT32))
        out.append(_int(f"COMPASS_USE{k}", 1, 0, 1, f"use compass {i + 1}: 0 no, 1 yes"))
        out += [_real(f"COMPASS_OFS{k}_{a}", v, -2000.0, 2000.0,
                      f"compass {i + 1} {a} offset, mGauss")
                for a, v in zip(AXES, ofs, strict=True)]
        out.append(_int("COMPASS_ORIENT" + k, 0, 0, 101,
                        f"compass {i + 1} rotation (ArduPilot's ROTATION_*, 0 none)"))
        out.append(_int("COMPASS_EXTERNAL" if i == 0 else f"COMPASS_EXTERN{k}", 0, 0, 2,
                        f"compass {i + 1}: 0 internal, 1 external, 2 forced external"))
    out += [
        _int("COMPASS_ENABLE", 1, 0, 1, "compasses enabled: 0 no, 1 yes"),
        _int("COMPASS_PRIMARY", 0, 0, 2, "primary compass: 0 first, 1 second, 2 third"),
        _real("COMPASS_DEC", 0.0, -math.pi, math.pi, "magnetic declination, rad"),
        _int("AHRS_ORIENTATION", 0, 0, 101, "board rotation (ArduPilot's ROTATION_*, 0 none)"),
    ]
    for prefix, offsets in zip(("INS_ACCOFFS", "INS_ACC2OFFS"), ACCEL_OFFSETS_M_S2, strict=True):
        out += [_real(f"{prefix}_{a}", v, -3.5, 3.5, f"accelerometer {a} offset, m/s/s")
                for a, v in zip(AXES, offsets, strict=True)]
    out += [_real(f"INS_ACCSCAL_{a}", 1.0, 0.8, 1.2, f"accelerometer {a} scale")
            for a in AXES]
    out += [_real(f"INS_GYROFFS_{a}", 0.0, -1.0, 1.0, f"gyro {a} offset, rad/s")
            for a in AXES]
    return out


def vehicle_specs(sysid: int) -> list[ParamSpec]:
    """Frame, flight modes, throttle failsafe and the system id."""
    out = [
        _int("FRAME_CLASS", FRAME_CLASS_TRI, FRAME_CLASS_TRI, FRAME_CLASS_TRI,
             "frame class: 7 Tri (fixed)"),
        _int("FRAME_TYPE", 1, 0, 19, "frame type (ignored for a Tri; ArduCopter default 1 X)"),
    ]
    out += [_int(f"FLTMODE{i}", FLTMODE_DEFAULT, 0, 28,
                 f"flight mode {i} (ArduCopter mode number; no RC mode switch here)")
            for i in range(1, 7)]
    out += [
        _int("FLTMODE_CH", 5, 0, 16, "RC channel of the flight-mode switch (0 none)"),
        _int("FS_THR_ENABLE", 1, 0, 7, "RC throttle failsafe: 0 off, 1 RTL, 3 land, ... "
             "(the simulated RC never fails)"),
        _int("FS_THR_VALUE", 975, 910, 1100, "throttle failsafe PWM, us", INT16),
        _int("FS_OPTIONS", 16, 0, 63, "failsafe options bitmask (ArduCopter's)", INT32),
        _int("RTL_ALT_FINAL", 0, 0, 0, "RTL's final altitude, cm: 0, RTL lands (fixed)",
             INT16),
    ]
    text = "MAVLink system id (takes effect at the next start)"
    out.append(_int(SYSID_NAMES[0], sysid, 1, 255, text, INT16))
    out.append(ParamSpec(SYSID_NAMES[1], INT16, float(sysid), 1.0, 255.0,
                         text + "; ArduPilot's newer name of SYSID_THISMAV",
                         same_as=SYSID_NAMES[0]))
    return out


def specs(sysid: int = 1) -> list[ParamSpec]:
    """Every parameter of this module, ``sysid`` the running vehicle's system id."""
    return radio_specs() + sensor_specs() + vehicle_specs(sysid)


NAMES = frozenset(s.name for s in specs())


def apply(vehicle: Vehicle, name: str, value: float) -> bool:
    """True if ``name`` is one of these (stored only); a new system id is announced."""
    if name not in NAMES:
        return False
    if name in SYSID_NAMES:
        vehicle.say(f"{name} {int(value)}: takes effect at the next start")
    return True
