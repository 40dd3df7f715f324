"""The I/O-free vehicle: modes, arming, takeoff, landing, targets, failsafes, on fake time
(its missions: tests/test_vehicle_mission.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.control.gains import Gains
from autopilot.vehicle.mission import MissionState
from autopilot.vehicle.modes import LandedState, Mode
from autopilot.vehicle.settings import VehicleSettings
from tests.support.bare_vehicle import airborne, make, texts


def test_initial_state_is_idle_on_the_ground():
    v = make()
    assert v.mode == Mode.STABILIZE and not v.armed and not v.flying
    assert v.landed_state == LandedState.ON_GROUND
    assert v.mission_state == MissionState.NO_MISSION
    v.step(1.0)
    assert v.flight.altitude_m == 0.0


def test_step_keeps_time_on_the_control_grid():
    v = make()
    v.step(1.2345)
    k = round(v.t_s / v.flight.dt_s)
    assert v.t_s == k * v.flight.dt_s and k == 617
    v.step(0.5)  # time never goes back
    assert k == round(v.t_s / v.flight.dt_s)


def test_arm_then_auto_disarm_after_the_delay():
    v = make(VehicleSettings(disarm_delay_s=2.0))
    assert v.arm(1.0).ok and v.armed
    v.step(2.9)
    assert v.armed
    v.step(10.0)
    assert not v.armed
    assert any("Auto-disarmed" in t for t in texts(v))


@pytest.mark.parametrize("mode", [Mode.LAND, Mode.RTL])
def test_arming_refused_in_unarmable_modes(mode):
    v = make()
    assert v.set_mode(mode, 0.0).ok
    result = v.arm(0.0)
    assert not result.ok and not v.armed
    assert any(t.startswith("PreArm:") and mode.name in t for t in texts(v))


def test_auto_needs_a_mission():
    v = make()
    assert not v.set_mode(Mode.AUTO, 0.0).ok
    assert v.mode == Mode.STABILIZE
    assert any("AUTO" in t for t in texts(v))


def test_force_arm_skips_checks_but_not_a_bad_state():
    v = make()
    v.set_mode(Mode.LAND, 0.0)
    assert v.arm(0.0, force=True).ok
    v2 = make()
    v2.flight.x[0] = math.nan
    assert not v2.arm(0.0, force=True).ok


def test_arming_check_zero_skips_state_checks_but_not_mode_checks():
    v = make(VehicleSettings(arming_check=0))
    v.flight.x[5] = 1.0  # "moving": refused with checks on
    assert v.arm(0.0).ok
    v2 = make(VehicleSettings(arming_check=0))
    v2.set_mode(Mode.LAND, 0.0)
    assert not v2.arm(0.0).ok
    v3 = make()
    v3.flight.x[5] = 1.0
    assert not v3.arm(0.0).ok and any("moving" in t for t in texts(v3))


def test_guided_takeoff_climbs_and_reports_landed_states():
    v = make()
    v.set_mode(Mode.GUIDED, 0.0)
    v.arm(0.0)
    assert v.takeoff(3.0, 0.0).ok
    v.step(1.0)
    assert v.landed_state == LandedState.TAKEOFF and v.flying
    v.step(8.0)
    assert v.landed_state == LandedState.IN_AIR
    assert abs(v.flight.altitude_m - 3.0) < 0.1
    assert np.hypot(*v.flight.pos_ned[0:2]) < 0.05


@pytest.mark.parametrize("alt", [math.nan, -1.0, 0.0, math.inf, 5000.0])
def test_takeoff_refuses_bad_altitudes(alt):
    v = make()
    v.set_mode(Mode.GUIDED, 0.0)
    v.arm(0.0)
    assert not v.takeoff(alt, 0.0).ok
    assert not v.flying


def test_takeoff_needs_guided_and_arming():
    v = make()
    assert not v.takeoff(2.0, 0.0).ok  # STABILIZE
    v.set_mode(Mode.GUIDED, 0.0)
    assert not v.takeoff(2.0, 0.0).ok  # disarmed
    v.arm(0.0)
    assert v.takeoff(2.0, 0.0).ok
    assert not v.takeoff(2.0, 0.1).ok  # already flying


def test_disarm_in_flight_needs_force():
    v = airborne()
    assert not v.disarm(v.t_s).ok and v.armed
    assert v.disarm(v.t_s, force=True).ok
    assert not v.armed and not v.flying and v.flight.altitude_m == 0.0


def test_land_mode_lands_and_disarms():
    v = airborne(2.0)
    t = v.t_s
    assert v.set_mode(Mode.LAND, t).ok
    assert v.landed_state == LandedState.LANDING
    v.step(t + 12.0)
    assert not v.armed and v.landed_state == LandedState.ON_GROUND
    assert "Landed, disarmed" in texts(v)


def test_rtl_returns_home_and_lands():
    v = airborne(2.0)
    t = v.t_s
    assert v.reposition(t, 4.0, 3.0, 2.0).ok
    v.step(t + 15.0)
    assert np.hypot(v.flight.pos_ned[0] - 4.0, v.flight.pos_ned[1] - 3.0) < 0.2
    assert v.set_mode(Mode.RTL, v.t_s).ok
    v.step(v.t_s + 40.0)
    assert not v.armed
    assert np.hypot(*v.flight.pos_ned[0:2]) < 0.3


def rtl_hold_over_home_s(loiter_s: float) -> float:
    """Seconds from arriving over home in RTL to the start of the descent."""
    v = airborne(2.0, VehicleSettings(rtl_loiter_s=loiter_s))
    assert v.reposition(v.t_s, 4.0, 0.0, 2.0).ok
    v.step(v.t_s + 12.0)
    assert v.set_mode(Mode.RTL, v.t_s).ok
    over_home_s = None
    while v.armed and v.t_s < 80.0:
        v.step(v.t_s + 0.05)
        n, e, d = v.flight.pos_ned
        if over_home_s is None and np.hypot(n, e) < 0.05:
            over_home_s = v.t_s
        if over_home_s is not None and -d < v.settings.rtl_alt_m - 0.1:
            return v.t_s - over_home_s
    raise AssertionError("RTL never descended over home")


def test_rtl_holds_above_home_for_its_loiter_time_then_lands():
    # RTL_LOIT_TIME 3000 ms: the descent starts 3 s later than without a hold.
    assert rtl_hold_over_home_s(3.0) - rtl_hold_over_home_s(0.0) == pytest.approx(3.0, abs=0.15)


def test_velocity_target_moves_then_holds_after_the_timeout():
    v = airborne(2.0)
    t0 = v.t_s
    assert v.set_target(t0, vel_ned=(0.5, 0.0, 0.0)).ok
    v.step(t0 + 0.9)
    assert v.flight.vel_ned[0] > 0.2
    v.step(t0 + 6.0)
    x_hold = v.flight.pos_ned[0]
    assert 0.3 < x_hold < 0.8  # moved about 0.5 m during the 1 s timeout, then held
    v.step(t0 + 9.0)
    assert abs(v.flight.pos_ned[0] - x_hold) < 0.05
    assert np.linalg.norm(v.flight.vel_ned) < 0.05


def test_position_target_with_feedforward_tracks_a_circle():
    v = airborne(2.0)
    t0 = v.t_s
    w, r = 0.5, 1.0
    errs = []
    for k in range(1, 401):  # 20 Hz for 20 s
        t = t0 + k * 0.05
        ang = w * (t - t0)
        pos = (r * math.cos(ang) - r, r * math.sin(ang), -2.0)
        vel = (-r * w * math.sin(ang), r * w * math.cos(ang), 0.0)
        acc = (-r * w * w * math.cos(ang), -r * w * w * math.sin(ang), 0.0)
        assert v.set_target(t, pos, vel, acc).ok
        v.step(t + 0.05)
        if k > 100:
            ang = w * (v.t_s - t0)
            want = np.array([r * math.cos(ang) - r, r * math.sin(ang), -2.0])
            errs.append(np.linalg.norm(v.flight.pos_ned - want))
    assert math.sqrt(np.mean(np.square(errs))) < 0.1


def test_targets_are_ignored_outside_guided_or_when_not_finite():
    v = airborne(2.0)
    assert not v.set_target(v.t_s, pos_ned=(math.nan, 0.0, -2.0)).ok
    assert not v.set_target(v.t_s, pos_ned=(1e6, 0.0, -2.0)).ok
    v.set_mode(Mode.LOITER, v.t_s)
    assert not v.set_target(v.t_s, pos_ned=(1.0, 0.0, -2.0)).ok


def test_gcs_failsafe_rtl_only_after_a_heartbeat_was_seen():
    v = airborne(2.0)
    v.step(v.t_s + 10.0)  # no heartbeat ever: no failsafe
    assert v.mode == Mode.GUIDED
    t = v.t_s
    v.gcs_heartbeat(t)
    v.step(t + 4.9)
    assert v.mode == Mode.GUIDED
    v.step(t + 5.1)
    assert v.mode == Mode.RTL and v.gcs_failsafe
    assert any("Failsafe" in x for x in texts(v))
    v.gcs_heartbeat(v.t_s)
    assert not v.gcs_failsafe


def test_gcs_failsafe_action_and_disable_follow_settings():
    v = airborne(2.0, VehicleSettings(fs_gcs_enable=5))
    v.gcs_heartbeat(v.t_s)
    v.step(v.t_s + 6.0)
    assert v.mode == Mode.LAND
    v2 = airborne(2.0, VehicleSettings(fs_gcs_enable=0))
    v2.gcs_heartbeat(v2.t_s)
    v2.step(v2.t_s + 6.0)
    assert v2.mode == Mode.GUIDED


def test_nonfinite_controller_output_levels_and_lands():
    v = airborne(2.0)
    good = v.flight.gains["pid"]
    rows = [list(r) for r in good.values]
    rows[2][0] = math.nan  # z kp
    v.flight.set_gains(Gains("pid", tuple(tuple(r) for r in rows)))
    v.step(v.t_s + 0.2)
    assert v.mode == Mode.LAND and v.nonfinite_events > 0
    assert any("not finite" in t for t in texts(v))
    v.flight.set_gains(good)
    v.step(v.t_s + 15.0)
    assert not v.armed  # landed with sane gains again


def test_controller_switch_in_flight_keeps_hovering():
    v = airborne(2.0)
    v.set_controller("ibsm")
    v.step(v.t_s + 5.0)
    assert abs(v.flight.altitude_m - 2.0) < 0.15
    assert np.hypot(*v.flight.pos_ned[0:2]) < 0.15


def test_wind_setting_reaches_the_plant():
    v = make()
    v.set_wind(3.0, 90.0)  # from the east: blows west
    wind = v.flight.params.environment.wind_ned_m_s
    assert wind[1] == pytest.approx(-3.0) and abs(wind[0]) < 1e-9
