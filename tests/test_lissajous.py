"""The one Lissajous-from-item function: the curve against its formula and its own
finite differences, and the navigator, the GCS plan and the codec using it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.mission.items.lissajous import Lissajous, lissajous_curve, lissajous_point
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Mission

ITEM = Lissajous(ax_m=3.0, ay_m=2.0, wx_rad_s=0.3, wy_rad_s=0.6, alt_m=4.0, duration_s=20.0,
                 x0_m=1.0, y0_m=-0.5, px_rad=0.2, py_rad=-0.1, yaw_deg=30.0)


def formula(tau: float) -> tuple[float, float, float]:
    """The item's curve written out by hand (NED: down = -altitude)."""
    return (1.0 + 3.0 * math.cos(0.3 * tau + 0.2), -0.5 + 2.0 * math.sin(0.6 * tau - 0.1), -4.0)


def test_curve_carries_the_item():
    c = lissajous_curve(ITEM)
    assert (c.ax_m, c.ay_m, c.wx_rad_s, c.wy_rad_s, c.alt_m, c.length_s) == (3, 2, .3, .6, 4, 20)
    assert (c.x0_m, c.y0_m, c.px_rad, c.py_rad) == (1.0, -0.5, 0.2, -0.1)
    assert c.yaw_rad == pytest.approx(math.pi / 6)
    assert c.duration_s == pytest.approx(20.0 + c.ramp_s)
    assert c.start_ned == pytest.approx(formula(0.0))
    assert c.end_ned == pytest.approx(formula(20.0))
    with pytest.raises(TypeError, match="not a Lissajous"):
        lissajous_curve(Waypoint(1, 2, 3))  # type: ignore[arg-type]


def test_flown_curve_is_the_formula_between_the_ramps():
    c = lissajous_curve(ITEM)
    t = np.linspace(c.ramp_s, c.length_s, 50)  # the warp is tau = t - ramp/2 there
    pos, vel, acc = c.flown(t)
    for k, tk in enumerate(t):
        assert tuple(pos[k]) == pytest.approx(formula(tk - c.ramp_s / 2), abs=1e-12)
    tau = t - c.ramp_s / 2
    assert vel[:, 0] == pytest.approx(-3.0 * 0.3 * np.sin(0.3 * tau + 0.2), abs=1e-12)
    assert vel[:, 1] == pytest.approx(2.0 * 0.6 * np.cos(0.6 * tau - 0.1), abs=1e-12)
    assert acc[:, 0] == pytest.approx(-3.0 * 0.09 * np.cos(0.3 * tau + 0.2), abs=1e-12)
    assert np.all(vel[:, 2] == 0.0) and np.all(acc[:, 2] == 0.0)


def test_velocity_and_acceleration_are_the_derivatives_everywhere():
    c = lissajous_curve(ITEM)
    h = 1e-4
    t = np.linspace(0.05, c.duration_s - 0.05, 400)  # ramps included
    p_minus, v_minus, _ = c.flown(t - h)
    p_plus, v_plus, _ = c.flown(t + h)
    _pos, vel, acc = c.flown(t)
    assert vel == pytest.approx((p_plus - p_minus) / (2 * h), abs=1e-6)
    assert acc == pytest.approx((v_plus - v_minus) / (2 * h), abs=1e-5)


def test_starts_and_ends_at_rest_then_holds():
    c = lissajous_curve(ITEM)
    pos, vel, acc = c.flown(np.array([0.0, c.duration_s, c.duration_s + 5.0]))
    assert tuple(pos[0]) == pytest.approx(c.start_ned, abs=1e-12)
    assert tuple(pos[1]) == pytest.approx(c.end_ned, abs=1e-12)
    assert tuple(pos[2]) == pytest.approx(c.end_ned, abs=1e-12)
    assert np.abs(vel).max() < 1e-12 and np.abs(acc).max() < 1e-12


def test_the_navigator_flies_the_same_curve():
    from autopilot.control.layout import R_ACC, R_POS, R_VEL, R_YAW
    from autopilot.flight.reference import LissajousSegment

    c = lissajous_curve(ITEM)
    seg = LissajousSegment.from_item(ITEM)
    t = np.linspace(0.0, c.duration_s, 300)
    rows = seg.sample(t)
    pos, vel, acc = c.flown(t)
    assert np.array_equal(rows[:, R_POS:R_POS + 3], pos)
    assert np.array_equal(rows[:, R_VEL:R_VEL + 3], vel)
    assert np.array_equal(rows[:, R_ACC:R_ACC + 3], acc)
    assert np.all(rows[:, R_YAW] == c.yaw_rad)
    assert (seg.duration_s, seg.start_ned, seg.end_ned) == (c.duration_s, c.start_ned,
                                                           c.end_ned)


def test_the_ground_station_and_the_codec_use_the_same_curve():
    from gcs.files.mission_plan import build_plan

    plan = build_plan(Mission("m", (Takeoff(4.0), ITEM)))
    (leg,) = plan.legs
    assert leg.curve == lissajous_curve(ITEM)
    for tau in (0.0, 3.3, 20.0):
        assert lissajous_point(ITEM, tau) == pytest.approx(formula(tau)[0:2], abs=1e-12)
