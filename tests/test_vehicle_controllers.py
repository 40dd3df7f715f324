"""Switching the control law in flight (PARAM_SET CTRL_TYPE), for every registered pair.

A switch restarts the new law's integrators; it must not make the vehicle jump.  The
oracle is the same flight (same wind and gust sequence) flown without a switch by either
law: over the seconds after the switch the vehicle may leave its reference (the hover
point, or the leg it was flying) and tilt only a little more than the worse of the two
does, without an attitude step, and stays within a mission's tracking bounds.  In
steady wind the restarted integrators must wind up again, so the margin there is wider
(measured: up to 0.07 m more than the unswitched laws in 3 m/s wind).  The vehicle
announces each controller as ``Controller: <label>`` (INFO), at start and on
every change, which is how a ground station names it without the registry.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.control import registry
from autopilot.control.layout import R_POS
from autopilot.flight.flight import Flight
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.params_table import apply_param, param_specs
from autopilot.mavlink.vehicle_protocol import VehicleProtocol
from autopilot.mission.model import Home
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle

M = mavlink2
PAIRS = [(a, b) for a in registry.names() for b in registry.names() if a != b]
WATCH_S = 5.0
SAMPLE_S = 0.02


class Rig:
    """One vehicle behind its MAVLink protocol, parameters wired as ``autopilot run`` does."""

    def __init__(self, controller: str, plant: str) -> None:
        self.vehicle = Vehicle(Flight(plant=plant, controller=controller), Home())
        f = self.vehicle.flight
        specs = param_specs(f.gains, f.controller, self.vehicle.settings)
        self.params = ParamServer(specs, on_change=self._changed)
        self.proto = VehicleProtocol(self.vehicle, self.params)
        self.mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        self.parser = M.MAVLink(None)

    def _changed(self, name: str, value: float) -> None:
        apply_param(self.vehicle, name, value, self.params.values)

    def poll(self) -> list:
        return [m for _, m in self.proto.poll(self.vehicle.t_s)]

    def set_ctrl_type(self, ctrl_type: int) -> list:
        """PARAM_SET CTRL_TYPE now; the replies."""
        msg = self.mav.param_set_encode(1, 1, b"CTRL_TYPE", float(ctrl_type),
                                        M.MAV_PARAM_TYPE_INT8)
        (decoded,) = self.parser.parse_buffer(msg.pack(self.mav))
        return [m for _, m in self.proto.handle(decoded, self.vehicle.t_s, "gcs")]


def texts(msgs: list) -> list[tuple[int, str]]:
    return [(m.severity, m.text) for m in msgs if m.get_type() == "STATUSTEXT"]


def fly_and_watch(v: Vehicle, seconds: float) -> tuple[float, float, float]:
    """Fly ``seconds``; the largest distance (m) from the reference point, tilt (deg)
    and change of tilt between samples 20 ms apart (deg)."""
    dev = tilt = step = 0.0
    prev = None
    end = v.t_s + seconds
    while v.t_s < end - 1e-9:
        v.step(v.t_s + SAMPLE_S)
        dev = max(dev, float(np.linalg.norm(v.flight.pos_ned - v.last_ref[R_POS:R_POS + 3])))
        roll, pitch, _ = np.degrees(v.flight.euler_rad)
        tilt = max(tilt, abs(roll), abs(pitch))
        if prev is not None:
            step = max(step, abs(roll - prev[0]), abs(pitch - prev[1]))
        prev = (roll, pitch)
    return dev, tilt, step


SITUATIONS = {  # situation -> margins over the oracle: position (m), attitude step (deg)
    "hover": (0.03, 0.5),
    "leg": (0.03, 0.5),
    "windy hover": (0.10, 1.0),
}
BOUND_M = {"hover": 0.05, "leg": 0.15, "windy hover": 0.30}
"""Largest distance from the reference after a switch (a mission's max tracking error)."""


def airborne(rig: Rig, situation: str) -> None:
    """Hover at 2 m in GUIDED; for 'leg', 2.5 s into a 1 m/s leg 6 m north; for 'windy
    hover', in 3 m/s wind from the east with seeded gusts."""
    v = rig.vehicle
    if situation == "windy hover":
        v.set_wind(3.0, 90.0)
        v.flight.rng = np.random.default_rng(7)
    assert v.set_mode(Mode.GUIDED, 0.0).ok and v.arm(0.0).ok and v.takeoff(2.0, 0.0).ok
    v.step(8.0)
    assert abs(v.flight.altitude_m - 2.0) < 0.1
    if situation == "leg":
        assert v.reposition(v.t_s, 6.0, 0.0, 2.0, speed_m_s=1.0).ok
        v.step(v.t_s + 2.5)
        assert 0.5 < v.flight.pos_ned[0] < 5.0 and float(np.linalg.norm(v.flight.vel_ned)) > 0.5
    rig.poll()


@functools.cache
def unswitched(controller: str, situation: str, plant: str) -> tuple[float, float, float]:
    """``fly_and_watch`` of the same flight, one law throughout (the oracle)."""
    rig = Rig(controller, plant)
    airborne(rig, situation)
    return fly_and_watch(rig.vehicle, WATCH_S)


@pytest.mark.parametrize("plant", ["paper", "full"])
@pytest.mark.parametrize("situation", list(SITUATIONS))
@pytest.mark.parametrize(("old", "new"), PAIRS)
def test_switching_controller_in_flight_does_not_jump(old, new, situation, plant):
    rig = Rig(old, plant)
    airborne(rig, situation)
    v = rig.vehicle
    replies = rig.set_ctrl_type(registry.spec(new).ctrl_type)
    assert v.flight.controller == new
    assert texts(replies) == [(M.MAV_SEVERITY_INFO, f"Controller: {registry.spec(new).label}")]
    dev, tilt, step = fly_and_watch(v, WATCH_S)
    assert v.armed and v.flying and v.mode == Mode.GUIDED
    # Little worse than either law flying the same seconds without a switch ...
    a, b = unswitched(old, situation, plant), unswitched(new, situation, plant)
    dev_margin, step_margin = SITUATIONS[situation]
    assert dev <= max(a[0], b[0]) + dev_margin, f"left the reference by {dev:.3f} m ({a}, {b})"
    assert tilt <= max(a[1], b[1]) + 1.0, f"tilted {tilt:.2f} deg ({a}, {b})"
    assert step <= max(a[2], b[2]) + step_margin, f"attitude stepped {step:.2f} deg in 20 ms"
    # ... and within the tracking bounds of a mission.
    assert dev < BOUND_M[situation], f"left the reference by {dev:.3f} m"


def test_the_controller_is_announced_at_start_and_only_on_a_change():
    rig = Rig(registry.DEFAULT, "paper")
    label = registry.spec(registry.DEFAULT).label
    assert (M.MAV_SEVERITY_INFO, f"Controller: {label}") in texts(rig.poll())
    same = rig.set_ctrl_type(registry.spec(registry.DEFAULT).ctrl_type)
    assert texts(same) == []  # PARAM_SET with the value it has: no change, nothing said
    assert [m.param_value for m in same if m.get_type() == "PARAM_VALUE"] == \
        [registry.spec(registry.DEFAULT).ctrl_type]


def test_an_unknown_ctrl_type_is_refused_and_keeps_the_controller():
    rig = Rig(registry.DEFAULT, "paper")
    rig.poll()
    replies = rig.set_ctrl_type(len(registry.CONTROLLERS))
    assert [m.error for m in replies if m.get_type() == "PARAM_ERROR"] == \
        [M.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE]
    assert rig.vehicle.flight.controller == registry.DEFAULT and texts(replies) == []
    assert math.isclose(rig.params.value("CTRL_TYPE"),
                        registry.spec(registry.DEFAULT).ctrl_type)
