"""The vehicle on realistic sensing: telemetry from the estimate and the GPS model,
EKF_STATUS_REPORT from the filter, SIM_GPS1_ENABLE and the EKF failsafe (as
ArduCopter's ``ekf_check``)."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.flight.filter_health import WITH_GPS, FilterHealth
from autopilot.flight.flight import Flight
from autopilot.mavlink.params_table import apply_param
from autopilot.mavlink.telemetry import Telemetry
from autopilot.mission.model import Home
from autopilot.vehicle.ekf_check import ITERATIONS, EkfCheck, over_threshold
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle
from sim.sensor_params import SensorParams
from tests.support.sensed_vehicle import hovering

HOME = Home()
pytestmark = pytest.mark.timeout(600)  # a cold kernel cache compiles the sensed loop


def health(vel=0.0, pos=0.0, compass=0.0) -> FilterHealth:
    return FilterHealth(vel, pos, 0.0, compass, WITH_GPS)


@pytest.mark.parametrize("vel,pos,compass,bad", [
    (0.5, 0.5, 0.5, False),
    (0.5, 5.0, 0.5, False),    # position alone never fails the check
    (0.9, 0.9, 0.0, True),     # velocity and position
    (0.9, 0.0, 0.9, True),     # velocity and compass
    (1.6, 0.0, 0.0, True),     # velocity at twice the threshold counts 2
    (1.5, 0.0, 0.0, False),
    (0.0, 0.9, 0.9, True),     # position with the compass
])
def test_the_check_is_arducopters(vel, pos, compass, bad):
    assert over_threshold(health(vel, pos, compass), 0.8) is bad
    assert over_threshold(health(vel, pos, compass), 0.0) is False      # 0: off


def test_ten_bad_checks_more_than_good_ones_trip_it_and_as_many_clear_it():
    c = EkfCheck()
    bad, good = health(2.0), health()
    seen = [c.update(0.1 * i, bad, 0.8) for i in range(ITERATIONS)]
    assert seen == [""] * (ITERATIONS - 1) + ["bad"] and c.bad
    assert c.update(1.0, bad, 0.8) == ""
    assert c.update(1.05, good, 0.8) == ""          # within the 0.1 s period: no look
    out = [c.update(1.1 + 0.1 * i, good, 0.8) for i in range(ITERATIONS)]
    assert out[-1] == "cleared" and not c.bad and out[:-1] == [""] * (ITERATIONS - 1)


def test_telemetry_reports_the_estimate_the_gps_and_a_healthy_filter():
    v = hovering()
    t = Telemetry(v, HOME)
    att = t.build("ATTITUDE")
    roll, pitch, yaw = v.flight.est_euler_rad
    assert (att.roll, att.pitch, att.yaw) == pytest.approx((roll, pitch, yaw), abs=1e-6)
    true_roll = v.flight.euler_rad[0]
    assert att.roll != pytest.approx(true_roll, abs=1e-9)     # not the truth
    lp = t.build("LOCAL_POSITION_NED")
    assert (lp.x, lp.y, lp.z) == pytest.approx(tuple(v.flight.est_pos_ned), abs=1e-5)
    assert np.linalg.norm(v.flight.est_pos_ned - v.flight.pos_ned) < 1.0
    gps = t.build("GPS_RAW_INT")
    assert gps.fix_type == mavlink2.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible == 14
    assert gps.h_acc == 153 and gps.vel_acc == 50
    ekf = t.build("EKF_STATUS_REPORT")
    assert ekf.flags == 831
    assert 0.0 < ekf.velocity_variance < 0.8 and 0.0 < ekf.pos_horiz_variance < 0.8


def test_a_hover_that_loses_its_gps_fails_safe_and_lands_nearby():
    """SIM_GPS1_ENABLE 0 at 10 m: GPS_RAW_INT says no GPS, the filter dead-reckons
    until its variances trip the failsafe, the vehicle lands within 20 m."""
    v = hovering()
    t = Telemetry(v, HOME)
    start = v.flight.pos_ned
    apply_param(v, "SIM_GPS1_ENABLE", 0.0, {})
    texts: list[str] = []
    now = v.t_s
    flags_seen = set()
    while v.armed and now < v.t_s + 120.0:
        now += 0.5
        v.step(now)
        texts += [e.text for e in v.take_events() if e.kind == "text"]
        flags_seen.add(t.build("EKF_STATUS_REPORT").flags)
    assert t.build("GPS_RAW_INT").fix_type == mavlink2.GPS_FIX_TYPE_NO_GPS
    assert "EKF variance" in texts
    assert "EKF Failsafe: changed to Land Mode" in texts
    assert texts.index("EKF variance") < texts.index("Landed, disarmed")
    assert not v.armed
    drift = np.linalg.norm((v.flight.pos_ned - start)[0:2])
    assert drift < 20.0
    no_abs = {f for f in flags_seen if not f & mavlink2.EKF_POS_HORIZ_ABS}
    assert no_abs, flags_seen                     # the absolute position flag dropped


def test_a_gps_glitch_parameter_is_gated_out():
    """SIM_GPS1_GLTCH_X = 0.0002 deg (about 22 m north on every fix): the estimate stays
    within a metre of the truth for 10 s, and the vehicle does not move off."""
    v = hovering(seed=2)
    start = v.flight.pos_ned
    apply_param(v, "SIM_GPS1_GLTCH_X", 0.0002, {})
    worst = 0.0
    now = v.t_s
    for _ in range(20):
        now += 0.5
        v.step(now)
        worst = max(worst, float(np.linalg.norm(v.flight.est_pos_ned - v.flight.pos_ned)))
    assert worst < 1.0
    assert np.linalg.norm((v.flight.pos_ned - start)[0:2]) < 1.0


def test_arming_without_a_gps_is_refused_as_arducopter_says_it():
    v = Vehicle(Flight(plant="full", controller="pid", sensors=SensorParams()), HOME)
    apply_param(v, "SIM_GPS1_ENABLE", 0.0, {})
    assert v.set_mode(Mode.GUIDED, 0.0).ok
    out = v.arm(0.0)
    assert not out.ok and "PreArm: Need Position Estimate" in out.text
    apply_param(v, "SIM_GPS1_ENABLE", 1.0, {})
    assert v.arm(0.0).ok


def test_raw_sensors_and_simstate_come_from_the_models_and_the_truth():
    """RAW_IMU: the accelerometer reads about -1 g on z in a hover (mG), SCALED_PRESSURE
    the standard atmosphere at home altitude plus the baro's height, SIMSTATE the truth;
    with ideal sensing none of them is sent."""
    v = hovering()
    t = Telemetry(v, HOME)
    imu = t.build("RAW_IMU")
    assert imu.zacc == pytest.approx(-1000, abs=60) and abs(imu.xacc) < 120
    baro = t.build("SCALED_PRESSURE")
    alt = HOME.alt_m + v.flight.altitude_m
    isa = 1013.25 * (1.0 - 2.25577e-5 * alt) ** 5.25588
    assert baro.press_abs == pytest.approx(isa, abs=0.05)        # 0.05 hPa ~ 0.4 m
    sim = t.build("SIMSTATE")
    assert (sim.roll, sim.pitch, sim.yaw) == pytest.approx(v.flight.euler_rad, abs=1e-6)
    assert sim.zacc == pytest.approx(-9.81, abs=0.5)
    ideal = Telemetry(Vehicle(Flight(plant="full", controller="pid"), HOME), HOME)
    assert [ideal.build(n) for n in ("RAW_IMU", "SCALED_PRESSURE", "SIMSTATE")] == [None] * 3
