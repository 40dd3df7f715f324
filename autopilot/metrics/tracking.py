"""Tracking metrics of a flight: rms and max 3-D position error and the paper's ITAE.

One implementation for ``autopilot fly`` (``FlightRecord.metrics``) and ``gcs fly``
(``gcs.files.flight_log``), on sampled arrays; pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.metrics.itae import itae_per_channel


def tracking_metrics(t_s: np.ndarray, errors: np.ndarray) -> dict[str, float]:
    """rms and max 3-D position error (m) and eq. 40 ITAE from per-channel errors.

    ``t_s`` (n,) s; ``errors`` (n, k) absolute errors whose first three columns are the
    x, y, z position errors (m); ITAE sums all k channels (``FlightRecord.errors`` gives
    the paper's six). No samples give NaN metrics.
    """
    e = np.asarray(errors, dtype=float)
    dist = np.linalg.norm(e[:, 0:3], axis=1)
    if len(dist) == 0:
        return {"rms_error_m": math.nan, "max_error_m": math.nan, "itae": math.nan}
    per = itae_per_channel(t_s, e)
    return {"rms_error_m": float(np.sqrt(np.mean(dist ** 2))),
            "max_error_m": float(dist.max()),
            "itae": float(per.sum()),
            "itae_per_channel": [float(v) for v in per]}
