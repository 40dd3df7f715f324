"""Accelerometer vibration (``accel_vibe_m_s2``) and VIBRATION with realistic sensing.

The oracle is ArduPilot's vibration measure applied to white noise, worked out here:
with a first-order low-pass of gain a = dt / (dt + 1 / (2 pi 5 Hz)) (AP_InertialSensor's
vibe floor filter), the difference d = x - lowpass(x) of white noise of spread sigma has
E[d^2] = (1 - a)^2 * 2 / (2 - a) * sigma^2; the 2 Hz low-pass of d^2 keeps that mean, and
one reading of it spreads by about sqrt(2 b / (2 - b)) of it (b the 2 Hz filter's gain),
so a mean of M well-spaced readings lies within 5 sqrt(2 b / (2 - b) / M) of it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.flight.flight import Flight
from autopilot.mavlink.telemetry import Telemetry
from autopilot.mission.model import Home
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle
from sim.sensor_file import sensor_params_from_dict
from sim.sensor_models import (
    NORMALS_PER_STEP,
    SAMPLE_ACCEL,
    SAMPLE_SIZE,
    VIBE_MEAN_SQUARE,
    initial_sensor_state,
    sensor_step,
)
from sim.sensor_params import SensorParams, pack_sensor_params

pytestmark = pytest.mark.timeout(600)  # a cold kernel cache compiles the sensed loop

HOME = Home()
DT = 0.002
A_FLOOR = DT / (DT + 1.0 / (2.0 * math.pi * 5.0))
B_VIBE = DT / (DT + 1.0 / (2.0 * math.pi * 2.0))
K_WHITE = (1.0 - A_FLOOR) ** 2 * 2.0 / (2.0 - A_FLOOR)
"""E[d^2] / sigma^2 of white noise (module docstring): about 0.91."""
READING_SPREAD = math.sqrt(2.0 * B_VIBE / (2.0 - B_VIBE))
"""Relative spread of one reading of the mean square: about 0.16."""


def expected_level(sigma: float) -> float:
    """VIBRATION (m/s/s) of white accelerometer noise of spread ``sigma``."""
    return math.sqrt(K_WHITE) * sigma


def at_rest(sp: np.ndarray, z: np.ndarray, thrust_ratio: float) -> tuple[np.ndarray, ...]:
    """Samples (n, SAMPLE_SIZE) and the final sensor state of a level vehicle at rest."""
    s = initial_sensor_state(sp, np.random.default_rng(0))
    q = np.array([1.0, 0.0, 0.0, 0.0])
    zero = np.zeros(3)
    out = np.zeros((z.shape[0], SAMPLE_SIZE))
    for k in range(z.shape[0]):
        sensor_step(s, q, q, zero, zero, zero, zero, z[k], sp, DT, False, thrust_ratio,
                    out[k])
    return out, s


def test_no_vibration_leaves_every_sample_as_it_was_whatever_the_thrust():
    sp = pack_sensor_params(SensorParams())
    z = np.random.default_rng(5).standard_normal((500, NORMALS_PER_STEP))
    still, _ = at_rest(sp, z, 0.0)
    hover, _ = at_rest(sp, z, 1.0)
    assert np.array_equal(still, hover)


def test_vibration_widens_the_accel_noise_with_the_same_draws_and_grows_with_thrust():
    """vibe 3 at half the hover thrust: the noise (sample less the silent one's) is the
    plain noise times sqrt(0.02^2 + 1.5^2) / 0.02, draw for draw; gyro, baro, compass as
    without vibration."""
    plain = SensorParams()
    sp0, sp = pack_sensor_params(plain), pack_sensor_params(SensorParams(accel_vibe_m_s2=3.0))
    silent = pack_sensor_params(SensorParams(accel_noise_m_s2=0.0))
    z = np.random.default_rng(6).standard_normal((400, NORMALS_PER_STEP))
    base, _ = at_rest(silent, z, 0.5)
    quiet, _ = at_rest(sp0, z, 0.5)
    loud, _ = at_rest(sp, z, 0.5)
    acc = slice(SAMPLE_ACCEL, SAMPLE_ACCEL + 3)
    gain = math.hypot(plain.accel_noise_m_s2, 1.5) / plain.accel_noise_m_s2
    np.testing.assert_allclose(loud[:, acc] - base[:, acc],
                               gain * (quiet[:, acc] - base[:, acc]), rtol=1e-9, atol=1e-12)
    others = np.r_[0:SAMPLE_ACCEL, SAMPLE_ACCEL + 3:SAMPLE_SIZE]
    assert np.array_equal(loud[:, others], quiet[:, others])


def test_the_monitor_measures_white_noise_as_ardupilot_would():
    """At rest with 0.5 m/s/s white noise the monitor's mean square, averaged over 20 s,
    is E[d^2] (module docstring) within 5 of its standard errors."""
    sigma = 0.5
    sp = pack_sensor_params(SensorParams(accel_noise_m_s2=sigma))
    z = np.random.default_rng(7).standard_normal((10_000, NORMALS_PER_STEP))
    s = initial_sensor_state(sp, np.random.default_rng(0))
    q, zero, row = np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.zeros(SAMPLE_SIZE)
    levels = []
    for k in range(z.shape[0]):
        sensor_step(s, q, q, zero, zero, zero, zero, z[k], sp, DT, False, 0.0, row)
        if k >= 1000 and k % 100 == 0:        # every 0.2 s once the filters settled
            levels.append(s[VIBE_MEAN_SQUARE:VIBE_MEAN_SQUARE + 3].copy())
    ms = np.array(levels)
    tol = 5.0 * READING_SPREAD / math.sqrt(ms.size)
    assert ms.mean() == pytest.approx(expected_level(sigma) ** 2, rel=tol)


def vibration(v: Vehicle, seconds: float) -> np.ndarray:
    """VIBRATION (x, y, z) every 0.2 s of vehicle time over ``seconds``."""
    t = Telemetry(v, HOME)
    out = []
    now = v.t_s
    for _ in range(int(round(seconds / 0.2))):
        now += 0.2
        v.step(now)
        m = t.build("VIBRATION")
        assert (m.clipping_0, m.clipping_1, m.clipping_2) == (0, 0, 0)
        out.append((m.vibration_x, m.vibration_y, m.vibration_z))
    return np.array(out)


def vehicle(vibe: float, plant: str = "full", seed: int = 1) -> Vehicle:
    return Vehicle(Flight(plant=plant, controller="pid",
                          sensors=SensorParams(accel_vibe_m_s2=vibe),
                          rng=np.random.default_rng(seed)), HOME)


def hover(v: Vehicle, alt_m: float = 10.0) -> None:
    assert v.set_mode(Mode.GUIDED, v.t_s).ok
    assert v.arm(v.t_s).ok and v.takeoff(alt_m, v.t_s).ok
    v.step(v.t_s + alt_m + 5.0)


def mean_square_within(levels: np.ndarray, sigma: float, more: float = 0.0) -> None:
    """The readings' mean square is white noise ``sigma``'s, within 5 standard errors
    below and that plus ``more`` (a fraction: the hover's own motion) above."""
    ms = float(np.mean(levels ** 2))
    want = expected_level(sigma) ** 2
    tol = 5.0 * READING_SPREAD / math.sqrt(levels.size)
    assert want * (1.0 - tol) < ms < want * (1.0 + tol + more), (ms, want)


@pytest.mark.parametrize("plant", ["full", "paper"])
def test_without_vibration_vibration_is_the_accel_noise_floor(plant):
    """Default sensors (no vibration): about 0.019 m/s/s on the ground and at hover (the
    hover's own motion may add up to 10 % to the mean square)."""
    v = vehicle(0.0, plant)
    v.step(1.0)
    sigma = SensorParams().accel_noise_m_s2
    mean_square_within(vibration(v, 4.0), sigma)
    hover(v)
    mean_square_within(vibration(v, 4.0), sigma, more=0.1)


@pytest.mark.parametrize("plant", ["full", "paper"])
def test_vibration_of_3_reads_about_3_at_hover_and_the_floor_on_the_ground(plant):
    """accel_vibe_m_s2 3: on the ground (rotors still, thrust 0) the floor; at hover
    sqrt(K) * sqrt(0.02^2 + 3^2), about 2.9 m/s/s, within 15 % (the thrust's own
    spread around hover adds to it); the flight stays on its estimate."""
    v = vehicle(3.0, plant)
    v.step(1.0)
    floor = SensorParams().accel_noise_m_s2
    mean_square_within(vibration(v, 4.0), floor)
    hover(v)
    levels = vibration(v, 4.0)
    want = expected_level(math.hypot(floor, 3.0))
    assert float(np.sqrt(np.mean(levels ** 2))) == pytest.approx(want, rel=0.15)
    assert np.linalg.norm(v.flight.est_pos_ned - v.flight.pos_ned) < 1.0
    assert abs(v.flight.pos_ned[2] + 10.0) < 1.0


def test_the_sensors_file_takes_the_vibration_and_the_accel_offsets():
    p = sensor_params_from_dict({"accel_vibe_m_s2": 3, "accel_offset_z_m_s2": -0.4})
    assert (p.accel_vibe_m_s2, p.accel_offset_z_m_s2) == (3.0, -0.4)
    with pytest.raises(ValueError, match="accel_vibe_m_s2 must be >= 0"):
        sensor_params_from_dict({"accel_vibe_m_s2": -1.0}, "file.yaml")
