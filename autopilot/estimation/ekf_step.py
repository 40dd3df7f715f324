"""One control period of the filter: predict with the IMU sample, fuse what is due.

``ekf_step`` is what the flight kernel calls once per control period with the sample row
of ``sim.sensor_models`` that the filter has reached: the IMU of that period, then the
GPS fix if the row holds one, the barometer every ``baro_every`` periods and the compass
every ``mag_every`` (``earth_field``: the earth's field NED, gauss).  ``ratios``
receives the test ratios (``RATIO_*``) and ``fused`` counts the fused GPS fixes,
barometer and compass samples.
"""

from __future__ import annotations

import numpy as np

from autopilot.estimation.ekf import (
    ekf_fuse_baro,
    ekf_fuse_gps,
    ekf_fuse_mag,
    ekf_predict,
)
from autopilot.estimation.ekf_params import E_BARO_EVERY, E_MAG_EVERY
from sim.jit import kernel
from sim.sensor_models import (
    SAMPLE_ACCEL,
    SAMPLE_BARO,
    SAMPLE_GPS_POS,
    SAMPLE_GPS_VALID,
    SAMPLE_GPS_VEL,
    SAMPLE_GYRO,
    SAMPLE_MAG,
)

FUSED_GPS, FUSED_BARO, FUSED_MAG = 0, 1, 2


@kernel
def ekf_step(x: np.ndarray, P: np.ndarray, sample: np.ndarray, k: int, dt_s: float,
             ep: np.ndarray, earth_field: np.ndarray, ratios: np.ndarray,
             fused: np.ndarray) -> None:
    """Predict over period ``k`` with ``sample``'s IMU, then fuse its due measurements."""
    ekf_predict(x, P, sample[SAMPLE_GYRO:SAMPLE_GYRO + 3],
                sample[SAMPLE_ACCEL:SAMPLE_ACCEL + 3], dt_s, ep)
    if sample[SAMPLE_GPS_VALID] > 0.5:
        if ekf_fuse_gps(x, P, sample[SAMPLE_GPS_POS:SAMPLE_GPS_POS + 3],
                        sample[SAMPLE_GPS_VEL:SAMPLE_GPS_VEL + 3], ep, ratios):
            fused[FUSED_GPS] += 1
    if k % max(1, int(ep[E_BARO_EVERY])) == 0:
        if ekf_fuse_baro(x, P, sample[SAMPLE_BARO], ep, ratios):
            fused[FUSED_BARO] += 1
    if k % max(1, int(ep[E_MAG_EVERY])) == 0:
        if ekf_fuse_mag(x, P, sample[SAMPLE_MAG:SAMPLE_MAG + 3], earth_field, ep, ratios):
            fused[FUSED_MAG] += 1
