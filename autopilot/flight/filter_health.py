"""How healthy the filter is, as ArduPilot reports it: EKF_STATUS_REPORT's variances and
flags, from a realistic flight's ``SensingState``.

Variances are square roots of test ratios, as EKF3's ``getVariances``: 1.0 is the gate.
While GPS fixes are fused they are the fusions' own ratios; once no fix has been fused
for ``GPS_TIMEOUT_S`` (GPS lost, or every fix refused), velocity and position become the
filter's own horizontal variance over the variance of a fix it would trust (the gate
squared times the GPS's error variance), which grows as it dead-reckons, so the EKF
failsafe (``vehicle.ekf_check``) sees the position go bad as ArduCopter's does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.estimation.ekf import D_POS, D_VEL, RATIO_HGT, RATIO_MAG, RATIO_POS, RATIO_VEL
from autopilot.estimation.ekf_params import (
    E_GPS_NOISE,
    E_GPS_STD_H,
    E_GPS_VEL_NOISE,
    E_POS_GATE,
    E_VEL_GATE,
)
from autopilot.estimation.ekf_step import FUSED_GPS
from autopilot.flight.sensing import SensingState
from sim.sensor_params import S_GPS_ENABLE

GPS_TIMEOUT_S = 1.0
"""No fused GPS fix for this long: the filter no longer has an absolute position."""

# EKF_STATUS_FLAGS (the MAVLink enum's values)
EKF_ATTITUDE, EKF_VELOCITY_HORIZ, EKF_VELOCITY_VERT = 1, 2, 4
EKF_POS_HORIZ_REL, EKF_POS_HORIZ_ABS, EKF_POS_VERT_ABS = 8, 16, 32
EKF_PRED_POS_HORIZ_REL, EKF_PRED_POS_HORIZ_ABS = 256, 512
WITH_GPS = (EKF_ATTITUDE | EKF_VELOCITY_HORIZ | EKF_VELOCITY_VERT | EKF_POS_HORIZ_REL
            | EKF_POS_HORIZ_ABS | EKF_POS_VERT_ABS | EKF_PRED_POS_HORIZ_REL
            | EKF_PRED_POS_HORIZ_ABS)
"""831: the flags of a healthy filter with GPS."""
WITHOUT_GPS = EKF_ATTITUDE | EKF_VELOCITY_VERT | EKF_POS_VERT_ABS


@dataclass(frozen=True)
class FilterHealth:
    """EKF_STATUS_REPORT's content: variances (sqrt of test ratios) and flags."""

    velocity: float
    pos_horiz: float
    pos_vert: float
    compass: float
    flags: int

    @property
    def has_position(self) -> bool:
        """True while the filter has an absolute horizontal position."""
        return bool(self.flags & EKF_POS_HORIZ_ABS)


def filter_health(s: SensingState) -> FilterHealth:
    """The health of the filter of ``s`` now (module docstring)."""
    r, ep, P = s.ratios, s.ep, s.ekf_P
    vel, pos = r[RATIO_VEL], r[RATIO_POS]
    flags = WITH_GPS
    if s.gps_age_s() > GPS_TIMEOUT_S:
        flags = WITHOUT_GPS
        pos = ((P[D_POS, D_POS] + P[D_POS + 1, D_POS + 1]) / 2.0
               / (ep[E_POS_GATE] ** 2 * (ep[E_GPS_STD_H] ** 2 + ep[E_GPS_NOISE] ** 2)))
        vel = ((P[D_VEL, D_VEL] + P[D_VEL + 1, D_VEL + 1]) / 2.0
               / (ep[E_VEL_GATE] ** 2 * ep[E_GPS_VEL_NOISE] ** 2))
    return FilterHealth(math.sqrt(max(vel, 0.0)), math.sqrt(max(pos, 0.0)),
                        math.sqrt(max(r[RATIO_HGT], 0.0)), math.sqrt(max(r[RATIO_MAG], 0.0)),
                        int(flags))


def first_fix_fused(sensing: SensingState) -> bool:
    """True once the filter has fused a GPS fix since its start (its position is the
    GPS's, not only its initial guess), or if the vehicle has no GPS to wait for."""
    return sensing.sp[S_GPS_ENABLE] < 0.5 or sensing.fused[FUSED_GPS] > 0
