"""A realistic vehicle waiting on the ground: its rotors stay still while its GPS,
sensors and filter run (as ArduPilot's do before arming), and arming waits for a
position estimate."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.control import registry
from autopilot.flight.filter_health import WITH_GPS
from autopilot.flight.flight import Flight
from autopilot.mavlink.params_table import apply_param
from autopilot.mavlink.telemetry import Telemetry
from autopilot.mission.model import Home
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle
from sim.sensor_params import SensorParams

HOME = Home()
pytestmark = pytest.mark.timeout(600)  # a cold kernel cache compiles the sensed loop


def on_the_ground(plant: str, controller: str, seed: int = 0) -> Vehicle:
    return Vehicle(Flight(plant=plant, controller=controller, sensors=SensorParams(),
                          rng=np.random.default_rng(seed)), HOME)


@pytest.mark.parametrize("plant,controller", [("full", c) for c in registry.names()]
                         + [("paper", "pid")])
def test_a_vehicle_waiting_to_arm_stands_still_while_its_filter_runs(plant, controller):
    v = on_the_ground(plant, controller)
    t = Telemetry(v, HOME)
    x0 = v.flight.x[0:12].copy()
    fixes = []
    now = 0.0
    for k in range(60):   # uneven passes, as a loaded loop or a high speedup makes them
        now = min(20.0, now + (0.004, 0.35, 1.3)[k % 3])
        v.step(now)
        if now > 1.0:     # the first fix reaches the filter after a GPS period and lag
            fixes.append(t.build("GPS_RAW_INT").fix_type)
    assert v.flight.t_s == pytest.approx(20.0)
    np.testing.assert_allclose(v.flight.x[0:12], x0, atol=1e-6)  # not a micrometre moved
    if plant == "full":
        assert np.all(np.abs(v.flight.x[13:16]) < 1.0)  # rad/s: the rotors never spun up
    assert set(fixes) == {mavlink2.GPS_FIX_TYPE_3D_FIX}
    ekf = t.build("EKF_STATUS_REPORT")
    assert ekf.flags == WITH_GPS
    assert max(ekf.velocity_variance, ekf.pos_horiz_variance, ekf.pos_vert_variance) < 0.8
    err = v.flight.est_pos_ned - v.flight.pos_ned
    assert np.linalg.norm(err[0:2]) < 2.0 and abs(err[2]) < 1.0
    sensed = v.flight.sensing
    assert sensed is not None and sensed.fused[0] > 80          # 5 Hz fixes for 20 s
    assert v.set_mode(Mode.GUIDED, v.t_s).ok and v.arm(v.t_s).ok


def test_arming_waits_for_fixes_the_filter_fused():
    v = on_the_ground("full", "pid", seed=1)
    assert v.set_mode(Mode.GUIDED, 0.0).ok
    v.step(5.0)
    apply_param(v, "SIM_GPS1_ENABLE", 0.0, {})
    v.step(8.0)
    out = v.arm(v.t_s)
    assert not out.ok and "PreArm: Need Position Estimate" in out.text
    apply_param(v, "SIM_GPS1_ENABLE", 1.0, {})
    v.step(8.1)                       # fixes again, not yet fused (the GPS's latency)
    assert "Need Position Estimate" in v.arm(v.t_s).text
    v.step(10.0)
    assert v.arm(v.t_s).ok


def test_the_vehicle_boots_until_its_filter_fused_a_first_fix_and_then_stays_up():
    v = on_the_ground("full", "pid", seed=2)
    t = Telemetry(v, HOME)
    assert v.booting and t.build("HEARTBEAT").system_status == mavlink2.MAV_STATE_BOOT
    assert t.build("LOCAL_POSITION_NED") is None
    assert t.build("EKF_STATUS_REPORT").flags == mavlink2.EKF_UNINITIALIZED
    assert v.set_mode(Mode.GUIDED, 0.0).ok
    out = v.arm(0.0)  # the filter's position is its initial guess, not yet the GPS's
    assert not out.ok and "PreArm: Need Position Estimate" in out.text
    now = 0.0
    while v.booting:
        assert now < 2.0, "no fix fused within a GPS period and its lag"
        assert v.flight.sensing.fused[0] == 0
        now += 0.02
        v.step(now)
    assert v.flight.sensing.fused[0] >= 1  # the first fix: out of BOOT in that pass
    assert t.build("HEARTBEAT").system_status == mavlink2.MAV_STATE_STANDBY
    assert t.build("LOCAL_POSITION_NED") is not None
    assert v.arm(v.t_s).ok and v.takeoff(2.0, v.t_s).ok
    v.step(v.t_s + 8.0)
    assert v.set_mode(Mode.LAND, v.t_s).ok
    v.step(v.t_s + 15.0)
    assert not v.armed  # landed: the filter restarts on the ground, the vehicle stays up
    assert not v.booting
    assert t.build("HEARTBEAT").system_status == mavlink2.MAV_STATE_STANDBY


def test_a_vehicle_without_gps_leaves_boot_but_cannot_arm():
    v = on_the_ground("full", "pid", seed=3)
    apply_param(v, "SIM_GPS1_ENABLE", 0.0, {})
    assert not v.booting  # nothing to wait for
    assert v.set_mode(Mode.GUIDED, 0.0).ok
    assert "PreArm: Need Position Estimate" in v.arm(0.0).text
