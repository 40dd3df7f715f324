"""Pre-arm checks: why arming would be refused (as ArduPilot's "PreArm: ..." texts).

The vehicle must be ready (its flight kernels loaded) and its state finite, even when
forced.  Otherwise the mode must be armable (not
RTL or LAND; AUTO needs a mission), and with ``arming_check`` non-zero the vehicle must
be on the ground, still and level, inside an enabled fence and, with realistic sensing,
have a GPS whose fixes the filter fused within ``GPS_TIMEOUT_S`` (without, the filter
has no position; the filter runs on the ground, ``stepping.rest_on_ground``).  ``arming_check`` 0
(ArduPilot's ARMING_CHECK 0) skips the state checks; the mode checks stay.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.flight.filter_health import GPS_TIMEOUT_S
from autopilot.flight.flight import Flight
from autopilot.vehicle.modes import UNARMABLE_MODES, Mode
from sim.sensor_params import S_GPS_ENABLE

ARM_MAX_ALT_M = 0.1
ARM_MAX_SPEED_M_S = 0.2
ARM_MAX_TILT_RAD = math.radians(15.0)
INITIALISING = "System not initialised"
"""ArduCopter's text while it boots (``AP_Arming_Copter``, also when forced); here while
``ready`` is False: the flight kernels are still being compiled or loaded."""


def prearm_failure(flight: Flight, mode: Mode, flying: bool, no_plan: str,
                   arming_check: int, force: bool = False, *,
                   outside_fence: bool = False, ready: bool = True,
                   first_fix: bool = True) -> str:
    """Why arming would be refused now ('' if it would not be).

    ``no_plan`` is why there is no mission to fly ('' when one is loaded);
    ``outside_fence`` that an enabled fence is breached where the vehicle stands
    (ArduPilot's "vehicle outside fence", an ARMING_CHECK check); ``ready`` False
    (booting) refuses first, even with ``force``; ``first_fix`` False (realistic sensing:
    the filter has not fused a GPS fix since the vehicle started) has no position.
    """
    if not ready:  # kernels still loading: nothing can fly, not even forced
        return INITIALISING
    if not np.all(np.isfinite(flight.x)):
        return "vehicle state is not finite"
    if force:
        return ""
    if mode in UNARMABLE_MODES:
        return f"mode {mode.name} is not armable"
    if mode == Mode.AUTO and no_plan:
        return f"AUTO needs a mission ({no_plan})"
    if arming_check == 0:  # the mode checks above stay mandatory
        return ""
    if flying or flight.altitude_m > ARM_MAX_ALT_M:
        return "not landed"
    if float(np.linalg.norm(flight.vel_ned)) > ARM_MAX_SPEED_M_S:
        return "vehicle is moving"
    roll, pitch, _ = flight.euler_rad
    if max(abs(roll), abs(pitch)) > ARM_MAX_TILT_RAD:
        return "vehicle is not level"
    if outside_fence:
        return "vehicle outside fence"
    if flight.sensing is not None and (flight.sensing.sp[S_GPS_ENABLE] < 0.5 or not first_fix
                                       or flight.sensing.gps_age_s() > GPS_TIMEOUT_S):
        return "Need Position Estimate"  # ArduCopter's text: no GPS, no position
    return ""
