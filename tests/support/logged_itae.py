"""The ITAE oracle of the tuning kernels: an experiment flown by the flight loop with a
log (``step_tests.fly_step``), its errors taken from the log and integrated in numpy
(``metrics.itae``), independently of the kernels' running sum."""

from __future__ import annotations

import numpy as np

from autopilot.control.gains import Gains
from autopilot.metrics.itae import itae_per_channel
from autopilot.tuning.step_tests import StepExperiment, fly_step, step_errors


def logged_itae_per_channel(exp: StepExperiment, gains: Gains) -> np.ndarray:
    """Each channel's eq. 40 ITAE (6,) of ``gains`` on ``exp``, from the logged flight; the
    flight must run to the end."""
    t, log = fly_step(exp, gains)
    assert len(t) == exp.periods
    err = step_errors(exp, log)
    # the kernel's grid: t = 0 (state before the first step, weight 0), then dt, 2 dt, ...
    return itae_per_channel(np.concatenate(([0.0], t)), np.vstack((np.zeros(6), err)))
