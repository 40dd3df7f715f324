"""The EKF failsafe, as ArduCopter's ``ekf_check``: bad variances for a second switch
the vehicle to LAND (FS_EKF_ACTION), good ones for as long clear it.

At 10 Hz the variances are judged over FS_EKF_THRESH: the compass over it counts 1;
velocity over it 1, over twice it 2; the check fails if the count reaches 2, or if the
position is over it with a count of at least 1.  Each failing check adds one to a
counter, each passing one takes one off; at ``ITERATIONS`` the variance is bad ("EKF
variance") and the failsafe acts; back at 0 it is cleared ("EKF Failsafe Cleared").
Pure: fed the health and the time, it says what happened.
"""

from __future__ import annotations

from autopilot.flight.filter_health import FilterHealth

CHECK_PERIOD_S = 0.1
ITERATIONS = 10


def over_threshold(h: FilterHealth, thresh: float) -> bool:
    """ArduCopter's ``ekf_over_threshold`` (module docstring); False if ``thresh`` <= 0."""
    if thresh <= 0.0:
        return False
    count = 1 if h.compass >= thresh else 0
    if h.velocity >= 2.0 * thresh:
        count += 2
    elif h.velocity >= thresh:
        count += 1
    return (h.pos_horiz >= thresh and count >= 1) or count >= 2


class EkfCheck:
    """The failsafe's counter and state."""

    def __init__(self) -> None:
        self.fail_count = 0
        self.bad = False
        self.next_s = 0.0

    def update(self, t_s: float, h: FilterHealth, thresh: float) -> str:
        """One look at time ``t_s``: "bad" when the variance turns bad, "cleared" when it
        recovers, "" otherwise (checks run every ``CHECK_PERIOD_S``)."""
        if t_s < self.next_s - 1e-9:          # (a grid of periods, in floating point)
            return ""
        self.next_s = t_s + CHECK_PERIOD_S
        if over_threshold(h, thresh):
            if self.fail_count < ITERATIONS:
                self.fail_count += 1
                if self.fail_count == ITERATIONS and not self.bad:
                    self.bad = True
                    return "bad"
            return ""
        if self.fail_count > 0:
            self.fail_count -= 1
            if self.bad and self.fail_count == 0:
                self.bad = False
                return "cleared"
        return ""
