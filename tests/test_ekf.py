"""The sensor models and the filter, against the plant's true state.

Oracles: the plant's own flight (the truth every sensor samples), the sensors' stated
statistics, and the chi-square distribution of the normalised estimation error squared
(NEES) of a consistent filter.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.control.layout import REF_SIZE
from autopilot.estimation.ekf import D_SIZE, X_POS, X_QUAT, X_SIZE, X_VEL, ekf_init, ekf_predict
from autopilot.estimation.ekf_params import matched_ekf_params, pack_ekf_params
from autopilot.estimation.replay import Truth, replay_filter, sense, truth_from_log
from autopilot.flight.closed_loop import LOG_EULER, LOG_POS, LOG_VEL
from autopilot.flight.flight import Flight
from sim.rigid_body import euler_to_quat, quat_to_euler
from sim.sensor_models import (
    SAMPLE_ACCEL,
    SAMPLE_BARO,
    SAMPLE_GPS_POS,
    SAMPLE_GPS_VALID,
    SAMPLE_GYRO,
    SAMPLE_MAG,
    earth_field_ned,
)
from sim.sensor_params import SensorParams, gps_period_steps, pack_sensor_params

DT = 0.002
CHI2_6_95 = (1.2373, 14.449)     # 2.5 % and 97.5 % quantiles of chi-square, 6 dof
SILENT = dict(gyro_noise_rad_s=0.0, gyro_bias_rad_s=0.0, gyro_bias_walk_rad_s2=0.0,
              accel_noise_m_s2=0.0, accel_bias_m_s2=0.0, accel_bias_walk_m_s3=0.0,
              baro_noise_m=0.0, baro_drift_m_s=0.0, mag_noise_gauss=0.0,
              gps_pos_std_h_m=0.0, gps_pos_std_v_m=0.0, gps_pos_noise_m=0.0,
              gps_vel_noise_m_s=0.0)


def fly_truth(seconds: float) -> Truth:
    """A manoeuvring flight of the full plant (IBSM): circles, a climb, yaw swings."""
    f = Flight(plant="full", controller="ibsm")
    f.place(0.0, 0.0, 5.0, 0.0)
    e0 = quat_to_euler(*f.x[6:10])
    n = int(round(seconds / DT))
    t = DT * np.arange(1, n + 1)
    ref = np.zeros((n, REF_SIZE))
    ref[:, 0] = 3.0 * np.sin(0.4 * t)
    ref[:, 1] = 3.0 * (1.0 - np.cos(0.4 * t))
    ref[:, 2] = -5.0 - np.sin(0.3 * t)
    ref[:, 9] = 0.3 * np.sin(0.2 * t)
    log = f.advance(ref).log
    pos = np.vstack(([0.0, 0.0, -5.0], log[:, LOG_POS:LOG_POS + 3]))
    vel = np.vstack((np.zeros(3), log[:, LOG_VEL:LOG_VEL + 3]))
    eul = np.vstack((e0, log[:, LOG_EULER:LOG_EULER + 3]))
    return truth_from_log(pos, vel, eul, DT)


@pytest.fixture(scope="module")
def truth() -> Truth:
    return fly_truth(60.0)


def run(truth: Truth, s: SensorParams, seed: int, pos_off=(0.0, 0.0, 0.0), yaw_off=0.0,
        edit=None):
    sp = pack_sensor_params(s)
    samples = sense(truth, sp, np.random.default_rng(seed), gps_period_steps(s, DT))
    if edit is not None:
        edit(samples)
    r, p, y = quat_to_euler(*truth.q_start[0])
    q0 = np.array(euler_to_quat(r, p, y + yaw_off))
    pos0 = truth.pos[0] - truth.vel[0] * DT + np.asarray(pos_off)
    rep = replay_filter(samples, pos0, truth.vel[0], q0, pack_ekf_params(
        matched_ekf_params(s)), sp, DT)
    return samples, rep


def test_silent_sensors_read_the_truth(truth):
    s = SensorParams(**SILENT)
    sp = pack_sensor_params(s)
    samples = sense(truth, sp, np.random.default_rng(0), 20)
    np.testing.assert_allclose(samples[:, SAMPLE_GYRO:SAMPLE_GYRO + 3], truth.omega_b,
                               atol=1e-12)
    np.testing.assert_allclose(samples[:, SAMPLE_BARO], -truth.pos[:, 2], atol=1e-12)
    fixes = samples[:, SAMPLE_GPS_VALID] > 0.5
    assert fixes.sum() == len(truth.pos) // 20
    np.testing.assert_allclose(samples[fixes, SAMPLE_GPS_POS:SAMPLE_GPS_POS + 3],
                               truth.pos[fixes], atol=1e-12)
    # a field that is 0.5 gauss long in any attitude; level, 60 deg down, north
    mag = samples[:, SAMPLE_MAG:SAMPLE_MAG + 3]
    np.testing.assert_allclose(np.linalg.norm(mag, axis=1), s.mag_field_gauss, rtol=1e-12)
    assert earth_field_ned(sp) == pytest.approx((0.25, 0.0, 0.5 * math.sin(math.radians(60))))
    # strapdown of the silent IMU from the true start follows the plant to a micrometre
    ep = pack_ekf_params(matched_ekf_params(s))
    x, P = np.zeros(X_SIZE), np.zeros((D_SIZE, D_SIZE))
    ekf_init(x, P, truth.pos[0] - truth.vel[0] * DT, np.zeros(3), truth.q_start[0], ep)
    for k in range(5000):
        ekf_predict(x, P, samples[k, SAMPLE_GYRO:SAMPLE_GYRO + 3],
                    samples[k, SAMPLE_ACCEL:SAMPLE_ACCEL + 3], DT, ep)
    assert np.abs(x[X_POS:X_POS + 3] - truth.pos[4999]).max() < 1e-5
    assert np.abs(x[X_VEL:X_VEL + 3] - truth.vel[4999]).max() < 1e-9


def test_sensor_noise_has_its_stated_spread(truth):
    """Noise minus the silent reading: sample standard deviation within the chi-square
    99.9 % band of its stated value (many thousand samples per axis)."""
    base = sense(truth, pack_sensor_params(SensorParams(**SILENT)),
                 np.random.default_rng(0), 20)
    s = replace(SensorParams(**SILENT), gyro_noise_rad_s=0.002, accel_noise_m_s2=0.03,
                baro_noise_m=0.1, mag_noise_gauss=0.004)
    noisy = sense(truth, pack_sensor_params(s), np.random.default_rng(1), 20)
    for sl, sigma in ((slice(0, 3), 0.002), (slice(3, 6), 0.03), (slice(6, 7), 0.1),
                      (slice(7, 10), 0.004)):
        d = (noisy[:, sl] - base[:, sl]).ravel()
        n = d.size
        ratio = float(d @ d) / (n * sigma ** 2)
        band = 3.3 * math.sqrt(2.0 / n)          # chi-square over n, 99.9 % (normal approx)
        assert abs(ratio - 1.0) < band, (sl, ratio)


def test_gps_error_is_gauss_markov_with_its_correlation_time(truth):
    """The slowly varying GPS error: stationary spread as stated, autocorrelation
    exp(-lag / tau) at one correlation time."""
    s = replace(SensorParams(**SILENT), gps_pos_std_h_m=0.5, gps_pos_tau_s=1.0)
    errs = []
    for seed in range(6):
        samples = sense(truth, pack_sensor_params(s), np.random.default_rng(seed), 1)
        errs.append(samples[:, SAMPLE_GPS_POS] - truth.pos[:, 0])
    e = np.concatenate(errs)
    assert e.std() == pytest.approx(0.5, rel=0.15)
    lag = int(1.0 / DT)
    rho = np.mean([np.corrcoef(x[:-lag], x[lag:])[0, 1] for x in errs])
    assert rho == pytest.approx(math.exp(-1.0), abs=0.12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_nees_of_position_and_velocity_lies_in_its_chi_square_band(truth, seed):
    """Realistic sensors over 60 s of manoeuvring: the NEES of (position, velocity)
    against the truth is inside the chi-square 95 % band (6 dof) for at least 90 % of
    the samples after the first 5 s, and its mean is near 6."""
    _, rep = run(truth, SensorParams(), seed)
    e = np.hstack((rep.x[:, X_POS:X_POS + 3] - truth.pos, rep.x[:, X_VEL:X_VEL + 3]
                   - truth.vel))
    nees = np.einsum("ni,nij,nj->n", e, np.linalg.inv(rep.P[:, :6, :6]), e)[2500:]
    inside = np.mean((nees > CHI2_6_95[0]) & (nees < CHI2_6_95[1]))
    assert inside >= 0.90, (inside, nees.mean())
    assert 3.0 < nees.mean() < 9.0
    assert rep.fused[0] > 0.95 * 60 * SensorParams().gps_rate_hz


def test_the_filter_converges_from_5_m_and_20_deg_off(truth):
    _, rep = run(truth, SensorParams(), 3, pos_off=(4.0, -3.0, 0.0),
                 yaw_off=math.radians(20.0))
    k = int(30.0 / DT)
    assert np.linalg.norm(rep.x[k:, X_POS:X_POS + 3] - truth.pos[k:], axis=1).max() < 0.5
    yaw = np.array([quat_to_euler(*q)[2] for q in rep.x[k:, X_QUAT:X_QUAT + 4]])
    true_yaw = np.array([quat_to_euler(*q)[2] for q in truth.q_end[k:]])
    err = np.angle(np.exp(1j * (yaw - true_yaw)))
    assert np.degrees(np.abs(err)).max() < 2.0


def test_a_20_m_gps_glitch_is_gated_out(truth):
    """From t = 30 s every fix is 20 m north of the truth: the estimate moves < 1 m."""
    start = int(30.0 / DT)

    def glitch(samples: np.ndarray) -> None:
        fixes = np.flatnonzero(samples[:, SAMPLE_GPS_VALID] > 0.5)
        samples[fixes[fixes >= start], SAMPLE_GPS_POS] += 20.0

    _, clean = run(truth, SensorParams(), 4)
    _, rep = run(truth, SensorParams(), 4, edit=glitch)
    window = slice(start, start + int(10.0 / DT))
    moved = np.abs(rep.x[window, X_POS] - truth.pos[window, 0])
    assert moved.max() < 1.0
    assert clean.fused[0] > rep.fused[0]                       # the glitched fixes refused


@pytest.mark.parametrize("key,value,words", [
    ("gyro_noise_rad_s", -0.1, "must be >= 0"),
    ("gps_lag_s", math.nan, "must be finite"),
    ("gps_rate_hz", 0.0, "must be > 0"),
])
def test_bad_sensor_values_are_refused_by_name(key, value, words):
    with pytest.raises(ValueError, match=f"mine.yaml: {key} {words}"):
        replace(SensorParams(), **{key: value}).check("mine.yaml")
