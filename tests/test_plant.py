"""Plant physics: equilibria, free fall, paper-vs-full agreement; the allocation (mixer,
``autopilot.control.allocation``) round trip and saturation."""

import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.control.allocation import hover_trim, mix, unmix
from autopilot.control.gains import ControlSettings, pack_control_settings
from autopilot.control.layout import C_WMAX
from sim.environment import ground_contact, wind_series
from sim.integrate import rk4_step
from sim.layout import PLANT_FULL, PLANT_PAPER
from sim.paper_model import paper_derivative
from sim.params import Environment, Rotors, SimParams, pack_plant_params
from sim.rigid_body import quat_to_euler
from sim.tricopter import full_derivative


def _params(**env) -> np.ndarray:
    return pack_plant_params(replace(SimParams(), environment=Environment(**env)))


def _alloc(params: SimParams | None = None) -> np.ndarray:
    """The control side's packed model (controller settings with the mixer) of ``params``."""
    return pack_control_settings(params or SimParams(), ControlSettings())


def test_paper_hover_trim_is_equilibrium():
    pp = _params()
    x = np.zeros(12)
    x[2] = -5.0
    out = np.zeros(12)
    u = np.array([0.814 * 9.8, 0.0, 0.0, 0.0])
    paper_derivative(x, u, np.zeros(3), pp, out)
    assert np.allclose(out, 0.0, atol=1e-12)


def test_full_hover_trim_is_equilibrium_with_tail_trim_near_9_deg():
    pp = _params()
    x, cmd = hover_trim(_alloc())
    out = np.zeros(17)
    full_derivative(x, cmd, np.zeros(3), pp, out)
    assert np.allclose(out, 0.0, atol=1e-9)
    assert np.degrees(cmd[3]) == pytest.approx(9.0, abs=0.2)
    thrusts = 5.5e-6 * cmd[:3] ** 2
    assert thrusts == pytest.approx([2.66, 2.66, 2.70], abs=0.06)


@pytest.mark.parametrize("kind", [PLANT_PAPER, PLANT_FULL])
def test_free_fall_accelerates_at_g(kind):
    pp = _params(drag_n_per_m_s=0.0)
    n = 12 if kind == PLANT_PAPER else 17
    x = np.zeros(n)
    x[2] = -100.0
    if kind == PLANT_FULL:
        x[6] = 1.0
    u = np.zeros(4)
    for _ in range(1000):
        rk4_step(kind, x, u, np.zeros(3), pp, 0.001)
    assert x[5] == pytest.approx(9.8, rel=1e-9)
    assert x[2] == pytest.approx(-100.0 + 0.5 * 9.8, rel=1e-9)


def test_ground_holds_vehicle_at_rest():
    x = np.zeros(12)
    x[2] = 0.01
    x[5] = 1.0
    x[6] = 0.2
    assert ground_contact(PLANT_PAPER, x)
    assert x[2] == 0.0 and x[5] == 0.0 and x[6] == 0.0


def _response(kind: int, pp: np.ndarray, cs: np.ndarray, du: np.ndarray, steps: int
              ) -> np.ndarray:
    """Roll, pitch, yaw and altitude after ``steps`` of 1e-4 s with trim + ``du`` held."""
    if kind == PLANT_FULL:
        x, _ = hover_trim(cs)
        back = np.zeros(4)
        unmix(x[13:16], x[16], cs, back)
        u = np.zeros(4)
        mix(back + du, cs, u)
    else:
        x = np.zeros(12)
        u = np.array([0.814 * 9.8, 0.0, 0.0, 0.0]) + du
    x[2] = -10.0  # well clear of the ground
    for _ in range(steps):
        rk4_step(kind, x, u, np.zeros(3), pp, 1e-4)
    euler = quat_to_euler(*x[6:10]) if kind == PLANT_FULL else x[6:9]
    return np.array([*euler, -x[2] - 10.0])


@pytest.mark.parametrize("channel,size", [(0, 0.16), (1, 0.004), (2, -0.004), (3, 0.002)])
def test_full_plant_agrees_with_paper_plant_at_small_angles(channel, size):
    """One of U1..U4 stepped on each plant's hover trim for 0.3 s: that channel's response
    (altitude, roll, pitch or yaw) agrees within 5 %.

    Compared as changes from each plant's own trimmed hover (the full plant hovers
    rolled about 3 deg against its tail side force).  Motor and servo lags are made
    negligible, since the paper plant has none.
    """
    base = replace(SimParams(), rotors=replace(Rotors(), motor_tau_s=1e-4, servo_tau_s=1e-4,
                                               servo_rate_rad_s=100.0))
    pp = pack_plant_params(base)
    cs = _alloc(base)
    du = np.zeros(4)
    du[channel] = size
    out = [3, 0, 1, 2][channel]  # U1 -> altitude, U2 -> roll, U3 -> pitch, U4 -> yaw
    d_paper = (_response(PLANT_PAPER, pp, cs, du, 3000)
               - _response(PLANT_PAPER, pp, cs, 0 * du, 3000))
    d_full = (_response(PLANT_FULL, pp, cs, du, 3000)
              - _response(PLANT_FULL, pp, cs, 0 * du, 3000))
    assert abs(d_paper[out]) > 1e-3
    assert d_full[out] == pytest.approx(d_paper[out], rel=0.05)


@pytest.mark.parametrize("u", [[8.0, 0.0, 0.0, 0.0], [8.0, 0.1, -0.05, 0.02],
                               [10.0, -0.2, 0.1, -0.05], [6.0, 0.05, 0.2, 0.08]])
def test_mixer_round_trips(u):
    cs = _alloc()
    act = np.zeros(4)
    sat = mix(np.array(u), cs, act)
    back = np.zeros(4)
    unmix(act[:3], act[3], cs, back)
    assert sat == 0
    assert back == pytest.approx(u, abs=1e-9)


def test_mixer_saturation_keeps_attitude_over_thrust():
    cs = _alloc()
    act = np.zeros(4)
    u = np.array([17.5, 0.3, 0.0, 0.0])  # near full thrust with a large roll demand
    assert mix(u, cs, act) == 1
    back = np.zeros(4)
    unmix(act[:3], act[3], cs, back)
    assert back[1] == pytest.approx(0.3, abs=1e-6)  # roll torque kept
    assert back[0] < 17.5  # thrust given up
    assert np.all(act[:3] <= 1050.0 + 1e-9)


def test_wind_series_is_seeded_and_has_the_mean():
    env = Environment(wind_ned_m_s=(-3.0, 0.0, 0.0), gust_std_m_s=0.9, gust_tau_s=2.0)
    a, _ = wind_series(50000, 0.01, env, np.random.default_rng(1))
    b, _ = wind_series(50000, 0.01, env, np.random.default_rng(1))
    assert np.array_equal(a, b)
    assert a[:, 0].mean() == pytest.approx(-3.0, abs=0.3)
    assert a[:, 1].std() == pytest.approx(0.9, rel=0.3)


def test_mixer_scales_roll_and_pitch_by_the_largest_factor_that_fits():
    """No U1 fits the whole attitude demand: roll and pitch are scaled by one factor,
    the largest at which some U1 keeps every rotor within [0, T_max]."""
    cs = _alloc()
    u = np.array([8.0, 0.8, -0.4, 0.02])  # beyond the rotors' torque authority
    act = np.zeros(4)
    assert mix(u, cs, act) == 1
    back = np.zeros(4)
    unmix(act[:3], act[3], cs, back)
    scale = back[1] / u[1]
    assert 0.5 < scale < 0.999
    assert back[2] / u[2] == pytest.approx(scale, rel=1e-6)  # roll and pitch alike
    assert back[3] == pytest.approx(u[3], abs=1e-6)  # yaw kept
    # a little more of the demand does not fit any more
    more = np.array([back[0], 1.01 * back[1], 1.01 * back[2], u[3]])
    act2 = np.zeros(4)
    assert mix(more, cs, act2) == 1
    back2 = np.zeros(4)
    unmix(act2[:3], act2[3], cs, back2)
    assert back2[1] < 1.01 * back[1] - 1e-6
    assert np.all(act[:3] <= cs[C_WMAX] + 1e-9) and np.all(act[:3] >= 0.0)


def _rot_x(a: float) -> np.ndarray:
    c, s_ = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s_], [0.0, s_, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s_ = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s_], [0.0, 1.0, 0.0], [-s_, 0.0, c]])


def _paper_eqs_4_to_9(x: np.ndarray, u: np.ndarray, wind: np.ndarray,
                      p: SimParams) -> np.ndarray:
    """Eqs. 4-9 derived, not transcribed: Newton-Euler for a rigid body under the paper's
    assumptions (section 2), in NED.

    Translation: m dv/dt = m g e_z - U1 b_z - drag (v - wind), the thrust U1 along the
    body's -z axis b_z = Rx(phi) Ry(theta) e_z, the rotation built from elementary
    matrices: the attitude eqs. 4-6 imply (yaw dropped; docs/design.md section 4).  Rotation:
    Euler's equations I dw/dt = tau - w x (I w), with the body rates taken equal to the
    Euler rates (the paper's small-angle assumption) and tau = (U2, U3, U4).  The result
    must equal the plant's derivative to rounding (a stated tolerance of 1e-12 relative
    over the RK4 run below)."""
    a, e = p.airframe, p.environment
    m = a.mass_kg
    inertia = np.diag([a.ixx_kg_m2, a.iyy_kg_m2, a.izz_kg_m2])
    phi, th = x[6], x[7]
    rates = x[9:12]
    body_z = _rot_x(phi) @ _rot_y(th) @ np.array([0.0, 0.0, 1.0])
    accel = (np.array([0.0, 0.0, a.gravity_m_s2]) - u[0] / m * body_z
             - e.drag_n_per_m_s * (x[3:6] - wind) / m)
    spin = np.linalg.solve(inertia, u[1:4] - np.cross(rates, inertia @ rates))
    return np.concatenate((x[3:6], accel, rates, spin))


@pytest.mark.parametrize("roll", [0.05, 1.2])  # inside and outside sin_cos's series
def test_paper_rk4_step_is_the_textbook_rk4_of_eqs_4_to_9(roll):
    """The paper plant's RK4 keeps its stages in scalars; against the four-stage formula
    on an independent derivative (a drag term makes the wind matter)."""
    p = replace(SimParams(), environment=Environment(drag_n_per_m_s=0.3))
    pp = pack_plant_params(p)
    x = np.array([1.0, -2.0, -3.0, 1.0, -0.5, 0.2, roll, -0.3, 0.2, 0.4, -0.2, 0.1])
    u = np.array([9.0, 0.02, -0.03, 0.004])
    wind = np.array([2.0, -1.0, 0.5])
    dt = 1e-3
    want = x.copy()
    for _ in range(50):
        f = lambda s: _paper_eqs_4_to_9(s, u, wind, p)  # noqa: E731
        k1 = f(want)
        k2 = f(want + 0.5 * dt * k1)
        k3 = f(want + 0.5 * dt * k2)
        k4 = f(want + dt * k3)
        want = want + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    got = x.copy()
    for _ in range(50):
        assert not rk4_step(PLANT_PAPER, got, u, wind, pp, dt)
    assert got == pytest.approx(want, rel=1e-12, abs=1e-13)


def test_full_rk4_step_is_the_textbook_rk4_of_its_derivative():
    """The full plant's RK4 keeps its stages in 14-tuples (the position never enters the
    derivative); against the four-stage formula over ``full_derivative`` on whole
    17-vectors, then the quaternion renormed, off the trim and in wind."""
    params = replace(SimParams(), environment=Environment(drag_n_per_m_s=0.3))
    pp = pack_plant_params(params)
    cs = _alloc(params)
    x, _ = hover_trim(cs)
    x[2] = -3.0
    x[3:6] = [1.0, -0.5, 0.2]
    x[6:10] = [0.99, 0.05, -0.08, 0.1]
    x[6:10] /= np.linalg.norm(x[6:10])
    x[10:13] = [0.3, -0.2, 0.1]
    cmd = np.array([x[13] * 1.05, x[14] * 0.97, x[15] * 1.02, x[16] + 0.05])
    wind = np.array([2.0, -1.0, 0.5])
    dt = 1e-3
    want = x.copy()
    for _ in range(50):
        def f(s):
            out = np.zeros(17)
            full_derivative(s, cmd, wind, pp, out)
            return out
        k1 = f(want)
        k2 = f(want + 0.5 * dt * k1)
        k3 = f(want + 0.5 * dt * k2)
        k4 = f(want + dt * k3)
        want = want + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        want[6:10] /= math.sqrt(float(np.sum(want[6:10] ** 2)))
    got = x.copy()
    for _ in range(50):
        assert not rk4_step(PLANT_FULL, got, cmd, wind, pp, dt)
    assert got == pytest.approx(want, rel=1e-12, abs=1e-12)
