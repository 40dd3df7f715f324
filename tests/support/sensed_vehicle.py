"""A vehicle on realistic sensing, in process, hovering: the start the sensing tests and
the ground station's GPS/EKF panel tests fly from."""

from __future__ import annotations

import numpy as np

from autopilot.flight.flight import Flight
from autopilot.mission.model import Home
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle
from sim.sensor_params import SensorParams


def hovering(alt_m: float = 10.0, seed: int = 1) -> Vehicle:
    """A full-plant PID vehicle on realistic sensing, out of BOOT (its filter has fused a
    first GPS fix on the ground), armed in GUIDED and hovering at ``alt_m`` (m)."""
    v = Vehicle(Flight(plant="full", controller="pid", sensors=SensorParams(),
                       rng=np.random.default_rng(seed)), Home())
    t = 0.0
    while v.booting:  # on the ground until the filter's first GPS fix (out of BOOT)
        assert t < 5.0, "no GPS fix fused"
        t += 0.1
        v.step(t)
    assert v.set_mode(Mode.GUIDED, t).ok
    assert v.arm(t).ok and v.takeoff(alt_m, t).ok
    v.step(t + alt_m + 5.0)
    v.take_events()
    return v
