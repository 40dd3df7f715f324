"""Geofence breaches and rally-point RTL: the pure checks, and the vehicle on fake time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.flight.flight import Flight
from autopilot.mission.areas import (
    BREACH_ALT_MAX,
    BREACH_CIRCLE,
    BREACH_POLYGON,
    FenceCircle,
    FencePolygon,
    FenceSettings,
    Geofence,
    RallyPoint,
    RallySettings,
    breach_text,
    breaches,
    rtl_destination,
)
from autopilot.mission.model import Home
from autopilot.vehicle.fence_monitor import FENCE_BREACH_MAXALT, FenceMonitor, recovery_mode
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle

HOME = Home()
ON = FenceSettings(enable=1)
SQUARE = FencePolygon(((-10.0, -10.0), (-10.0, 10.0), (10.0, 10.0), (10.0, -10.0)))


# --------------------------------------------------------------------------- pure checks


def test_disabled_fence_never_breaches():
    assert breaches(0, 0, 1e4, Geofence((SQUARE,)), FenceSettings(enable=0)) == 0


@pytest.mark.parametrize(("pos", "want"), [
    ((0, 0, 99.9), 0),
    ((0, 0, 100.1), BREACH_ALT_MAX),
    ((299.0, 0, 5), 0),
    ((0, -301.0, 5), BREACH_CIRCLE),
    ((250.0, 250.0, 150.0), BREACH_ALT_MAX | BREACH_CIRCLE),  # 353.6 m from home
])
def test_altitude_ceiling_and_home_circle(pos, want):
    assert breaches(*pos, None, ON) == want


def test_polygon_and_circle_areas():
    fence = Geofence((SQUARE,), (FenceCircle(5.0, 5.0, 2.0, inclusion=False),))
    assert breaches(0, 0, 5, fence, ON) == 0
    assert breaches(10.5, 0, 5, fence, ON) == BREACH_POLYGON  # outside the square
    assert breaches(5.5, 5.5, 5, fence, ON) == BREACH_POLYGON  # inside the exclusion circle
    assert breaches(10.5, 0, 5, fence, FenceSettings(enable=1, types=BREACH_ALT_MAX)) == 0
    # two inclusion areas: both must hold (ArduPilot's default FENCE_OPTIONS)
    two = Geofence((SQUARE,), (FenceCircle(0.0, 0.0, 5.0),))
    assert breaches(7, 0, 5, two, ON) == BREACH_POLYGON
    assert breaches(3, 0, 5, two, ON) == 0


def test_a_breach_clears_only_margin_back_inside():
    s = FenceSettings(enable=1, alt_max_m=10.0, margin_m=2.0)
    assert breaches(0, 0, 9, None, s) == 0
    assert breaches(0, 0, 9, None, s, held=BREACH_ALT_MAX) == BREACH_ALT_MAX
    assert breaches(0, 0, 7.9, None, s, held=BREACH_ALT_MAX) == 0
    fence = Geofence((SQUARE,))
    assert breaches(9.0, 0, 5, fence, s) == 0  # 1 m inside the square
    assert breaches(9.0, 0, 5, fence, s, held=BREACH_POLYGON) == BREACH_POLYGON
    assert breaches(7.5, 0, 5, fence, s, held=BREACH_POLYGON) == 0
    assert breaches(0, 299, 5, None, s, held=BREACH_CIRCLE) == BREACH_CIRCLE


def test_breach_text_is_ardupilots_wording():
    assert breach_text(BREACH_ALT_MAX) == "Max Alt fence"
    assert breach_text(BREACH_CIRCLE | BREACH_POLYGON) == "Circle and Polygon fences"
    assert breach_text(7) == "Max Alt, Circle and Polygon fences"


@pytest.mark.parametrize(("action", "mode", "want"), [
    (0, Mode.GUIDED, None), (1, Mode.GUIDED, Mode.RTL), (2, Mode.GUIDED, Mode.LAND),
    (3, Mode.AUTO, Mode.RTL), (4, Mode.AUTO, Mode.LAND), (5, Mode.AUTO, Mode.LAND),
    (1, Mode.RTL, None), (1, Mode.LAND, None), (2, Mode.RTL, Mode.LAND),
])
def test_fence_action_numbers(action, mode, want):
    assert recovery_mode(FenceSettings(enable=1, action=action), mode) == want


def test_monitor_counts_new_breaches_only():
    m = FenceMonitor()
    s = FenceSettings(enable=1, alt_max_m=10.0)
    assert m.check(1.0, 0, 0, 5, None, s, True, Mode.GUIDED) is None
    b = m.check(2.0, 0, 0, 11, None, s, True, Mode.GUIDED)
    assert b.text == "Max Alt fence breached" and b.mode == Mode.RTL
    assert m.check(2.5, 0, 0, 12, None, s, True, Mode.RTL) is None  # still the same breach
    assert (m.breached, m.count, m.last_breach_s, m.breach_type) == (1, 1, 2.0,
                                                                    FENCE_BREACH_MAXALT)
    assert m.check(3.0, 0, 0, 5, None, s, True, Mode.RTL) is None and m.breached == 0
    assert m.check(4.0, 0, 0, 11, None, s, True, Mode.RTL).mode is None
    assert m.count == 2


RALLY = (RallyPoint(8.0, 0.0, 5.0), RallyPoint(-30.0, 0.0, 5.0))


@pytest.mark.parametrize(("here", "settings", "want"), [
    ((5.0, 0.0), RallySettings(0.3, True), RALLY[0]),  # rally 3 m, home 5 m
    ((2.0, 0.0), RallySettings(0.3, True), None),  # home nearer, and a candidate
    ((2.0, 0.0), RallySettings(0.3, False), RALLY[0]),  # home not a candidate
    ((3.0, 0.0), RallySettings(0.004, False), None),  # rally 5 m > 4 m limit, home 3 m
    ((5.0, 0.0), RallySettings(0.002, False), RALLY[0]),  # beyond, but home (5 m) further
    ((5.0, 0.0), RallySettings(0.0, False), RALLY[0]),  # 0: no limit
    ((-20.0, 0.0), RallySettings(0.3, True), RALLY[1]),  # the nearest of two
    ((0.0, 0.0), RallySettings(0.3, True), None),
])
def test_rally_choice_follows_ap_rally(here, settings, want):
    assert rtl_destination(*here, RALLY, settings) == want


def test_no_rally_points_means_home():
    assert rtl_destination(100.0, 0.0, (), RallySettings()) is None


# --------------------------------------------------------------------------- the vehicle


def make() -> Vehicle:
    return Vehicle(Flight(plant="paper"), HOME)


def texts(v: Vehicle) -> list[str]:
    return [e.text for e in v.take_events() if e.kind == "text"]


def hover_at(v: Vehicle, north: float, east: float, alt: float) -> float:
    """GUIDED takeoff and reposition to (north, east, alt); returns the time reached."""
    assert v.set_mode(Mode.GUIDED, 0.0).ok and v.arm(0.0).ok
    assert v.takeoff(alt, 0.0).ok
    t = alt / v.settings.climb_speed_m_s + 3.0
    v.step(t)
    assert v.reposition(t, north, east, alt).ok
    t += math.hypot(north, east) / v.settings.cruise_speed_m_s + 4.0
    v.step(t)
    assert np.allclose(v.flight.pos_ned, [north, east, -alt], atol=0.15)
    return t


def fly_until_landed(v: Vehicle, t: float, limit_s: float = 120.0) -> float:
    end = t + limit_s
    while v.flying and t < end:
        t += 1.0
        v.step(t)
    assert not v.flying and not v.armed
    return t


def test_climb_through_the_altitude_fence_turns_to_rtl():
    v = make()
    v.apply_fence_settings(FenceSettings(enable=1, alt_max_m=3.0, margin_m=0.5))
    t = hover_at(v, 0.0, 0.0, 2.0)
    v.take_events()
    assert v.set_target(t, pos_ned=(0.0, 0.0, -6.0)).ok  # guided climb to 6 m
    while v.mode == Mode.GUIDED and t < 40.0:
        t += 0.1
        v.step(t)
    said = texts(v)
    assert v.mode == Mode.RTL and "Max Alt fence breached" in said
    m = v.fence_monitor
    assert m.count == 1 and m.breached & BREACH_ALT_MAX and m.last_breach_s <= t + 1e-9
    # it broke the ceiling only just: the check runs at least every 0.5 s of flight
    assert v.flight.altitude_m < 3.0 + 0.5
    fly_until_landed(v, t)
    # the RTL returned below the ceiling less its margin (RTL_ALT 5 m is above it)
    assert m.breached == 0 and np.hypot(*v.flight.pos_ned[:2]) < 0.5


def test_report_only_breach_keeps_the_mode():
    v = make()
    v.apply_fence_settings(FenceSettings(enable=1, alt_max_m=3.0, action=0))
    t = hover_at(v, 0.0, 0.0, 2.0)
    assert v.set_target(t, pos_ned=(0.0, 0.0, -4.0)).ok
    v.step(t + 8.0)
    assert v.mode == Mode.GUIDED and "Max Alt fence breached" in texts(v)
    assert v.fence_monitor.breached == BREACH_ALT_MAX


def test_arming_outside_an_enabled_fence_is_refused():
    v = make()
    v.set_fence(Geofence(circles=(FenceCircle(0.0, 0.0, 3.0, inclusion=False),)), 0.0)
    assert v.arm(0.0).ok  # the fence is off: FENCE_ENABLE 0
    assert v.disarm(0.1).ok
    v.apply_fence_settings(FenceSettings(enable=1))
    out = v.arm(0.2)
    assert not out.ok and out.text == "PreArm: vehicle outside fence"
    assert "PreArm: vehicle outside fence" in texts(v)
    v.set_fence(Geofence((SQUARE,)), 0.3)  # home inside the square: allowed
    assert v.arm(0.4).ok


def _rtl_landing(rally: tuple[RallyPoint, ...], settings: RallySettings) -> np.ndarray:
    v = make()
    v.apply_fence_settings(rally=settings)
    v.set_rally(rally, 0.0)
    t = hover_at(v, 5.0, 0.0, 3.0)
    assert v.set_mode(Mode.RTL, t).ok
    fly_until_landed(v, t)
    return v.flight.pos_ned.copy()


def test_rtl_lands_at_the_nearest_rally_point_within_the_limit():
    # from (5, 0): rally (8, 0) 3 m away, home 5 m, RALLY_LIMIT_KM 0.004 (4 m)
    pos = _rtl_landing((RallyPoint(8.0, 0.0, 4.0), RallyPoint(-20.0, 0.0, 4.0)),
                       RallySettings(0.004, False))
    assert math.hypot(pos[0] - 8.0, pos[1] - 0.0) < 0.5 and abs(pos[2]) < 0.05


def test_rtl_lands_at_home_when_the_rally_point_is_beyond_the_limit():
    # from (5, 0): rally (12, 0) 7 m away > 4 m limit, home 5 m away and nearer
    pos = _rtl_landing((RallyPoint(12.0, 0.0, 4.0),), RallySettings(0.004, False))
    assert math.hypot(pos[0], pos[1]) < 0.5


def test_a_mission_rtl_item_flown_in_auto_goes_to_the_rally_point():
    from autopilot.mission.items.rtl import ReturnToLaunch
    from autopilot.mission.items.takeoff import Takeoff
    from autopilot.mission.items.waypoint import Waypoint
    from autopilot.mission.model import Mission
    from autopilot.vehicle.mission import Plan

    v = make()
    v.apply_fence_settings(rally=RallySettings(0.3, False))
    v.set_rally((RallyPoint(6.0, 0.0, 3.0),), 0.0)
    plan = Plan(Mission("m", (Takeoff(3.0), Waypoint(4.0, 0.0, 3.0), ReturnToLaunch())))
    assert v.load_plan(plan, 0.0).ok
    assert v.set_mode(Mode.AUTO, 0.0).ok and v.arm(0.0).ok
    fly_until_landed(v, 0.0)
    pos = v.flight.pos_ned
    assert math.hypot(pos[0] - 6.0, pos[1]) < 0.5
