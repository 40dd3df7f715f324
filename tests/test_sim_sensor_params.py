"""ArduPilot SITL's sensor parameters on the vehicle's sensor models: each moves what the
models read by what it says, in SITL's units, a value out of range is refused, and with
ideal sensing they are stored without effect.

The expected figures come from the parameters' meaning (SITL's units: deg/s, m/s/s, m,
mGauss, Hz, ms) and the noise's own statistics, never from the code under test: a mean
of N readings of noise sigma moves by at most 5 sigma / sqrt(N), a spread estimated
from N readings is within 5 / sqrt(2 N) of the true one."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.flight.flight import Flight
from autopilot.mavlink import params_sim
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.params_table import apply_param, param_specs
from autopilot.mavlink.telemetry import Telemetry
from autopilot.mission.model import Home
from autopilot.vehicle.vehicle import Vehicle
from sim.sensor_models import SAMPLE_BARO, SAMPLE_GPS_VALID
from sim.sensor_params import SensorParams

pytestmark = pytest.mark.timeout(600)  # a cold kernel cache compiles the sensed loop

HOME = Home()
G = 9.80665                 # RAW_IMU's accelerations are in mG (ArduPilot's GRAVITY_MSS)
DT = 0.002                  # the control period, s
N = 100                     # readings per estimate, 10 ms apart
DEFAULT = SensorParams()


def resting(seed: int = 1, sensors: SensorParams | None = DEFAULT) -> Vehicle:
    """A vehicle on the ground, disarmed, its filter running for 1 s."""
    v = Vehicle(Flight(plant="full", controller="pid", sensors=sensors,
                       rng=np.random.default_rng(seed)), HOME)
    v.step(1.0)
    v.take_events()
    return v


def readings(v: Vehicle, name: str, fields: tuple[str, ...], n: int = N,
             every_s: float = 0.01) -> np.ndarray:
    """(n, len(fields)) of message ``name`` taken every ``every_s`` of vehicle time."""
    t = Telemetry(v, HOME)
    out = []
    now = v.t_s
    for _ in range(n):
        now += every_s
        v.step(now)
        m = t.build(name)
        out.append([getattr(m, f) for f in fields])
    return np.array(out, dtype=float)


def test_the_defaults_are_the_models_in_sitl_units():
    d = {s.name: s.default for s in params_sim.specs()}
    assert d["SIM_ACC1_RND"] == pytest.approx(DEFAULT.accel_noise_m_s2, rel=1e-6)
    assert d["SIM_GYR1_RND"] == pytest.approx(DEFAULT.gyro_noise_rad_s * 180 / math.pi,
                                              rel=1e-6)
    assert d["SIM_BARO_RND"] == pytest.approx(DEFAULT.baro_noise_m, rel=1e-6)
    assert d["SIM_GPS1_HZ"] == DEFAULT.gps_rate_hz
    assert d["SIM_GPS1_LAG_MS"] == pytest.approx(DEFAULT.gps_lag_s * 1000.0)
    for a in "XYZ":
        assert d[f"SIM_ACC1_BIAS_{a}"] == 0.0 and d[f"SIM_MAG1_OFS_{a}"] == 0.0
    other = {s.name: s.default for s in params_sim.specs(
        SensorParams(accel_noise_m_s2=0.05, mag_offset_y_gauss=0.1, gps_lag_s=0.2))}
    assert (other["SIM_ACC1_RND"], other["SIM_MAG1_OFS_Y"]) == (0.05, pytest.approx(100.0))
    assert other["SIM_GPS1_LAG_MS"] == 200.0
    assert set(d) <= {s.name for s in param_specs(Flight().gains, "pid")}
    table = {s.name: s.default for s in param_specs(Flight().gains, "pid", sensors=SensorParams(
        accel_noise_m_s2=0.05))}                  # a vehicle started with a sensors file
    assert table["SIM_ACC1_RND"] == 0.05


@pytest.mark.parametrize("name,bad", [
    ("SIM_ACC1_RND", -0.1), ("SIM_GYR1_RND", -1.0), ("SIM_BARO_RND", 11.0),
    ("SIM_ACC1_BIAS_Z", 6.0), ("SIM_MAG1_OFS_X", -2500.0), ("SIM_GPS1_HZ", 0.0),
    ("SIM_GPS1_LAG_MS", 1500.0), ("SIM_GPS1_HZ", 5.5),
])
def test_a_value_out_of_range_is_refused_as_any_parameter(name, bad):
    """PARAM_SET of a bad value: the old value comes back with VALUE_OUT_OF_RANGE and
    the models never hear of it."""
    v = Vehicle(Flight(plant="paper", sensors=DEFAULT), HOME)
    sp = v.flight.sensing.sp.copy()
    changes: list[tuple[str, float]] = []

    def on_change(n: str, x: float) -> None:
        changes.append((n, x))
        apply_param(v, n, x, {})

    server = ParamServer(list(params_sim.specs()), on_change=on_change)
    before = server.values[name]
    gcs = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    msg = gcs.param_set_encode(1, 1, name.encode(), bad, mavlink2.MAV_PARAM_TYPE_REAL32)
    (decoded,) = mavlink2.MAVLink(None).parse_buffer(msg.pack(gcs))
    out = server.handle(decoded, 0.0)
    assert [m.get_type() for m in out] == ["PARAM_VALUE", "PARAM_ERROR"]
    assert out[0].param_value == before and server.values[name] == before
    assert out[1].error == mavlink2.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
    assert changes == [] and np.array_equal(v.flight.sensing.sp, sp)


def test_accel_bias_z_shifts_the_raw_imu_z_mean_by_its_value():
    """SIM_ACC1_BIAS_Z 0.5 m/s/s: RAW_IMU z (mG) moves by 0.5 m/s/s; x and y stay."""
    v = resting()
    fields = ("xacc", "yacc", "zacc")
    before = readings(v, "RAW_IMU", fields) * G / 1000.0
    apply_param(v, "SIM_ACC1_BIAS_Z", 0.5, {})
    after = readings(v, "RAW_IMU", fields) * G / 1000.0
    # noise per reading: the sensor's, plus RAW_IMU's 1 mG rounding (uniform)
    sigma = math.hypot(DEFAULT.accel_noise_m_s2, G / 1000.0 / math.sqrt(12.0))
    tol = 5.0 * sigma * math.sqrt(2.0 / N)
    shift = after.mean(axis=0) - before.mean(axis=0)
    assert shift[2] == pytest.approx(0.5, abs=tol)
    assert abs(shift[0]) < tol and abs(shift[1]) < tol


def test_accel_and_gyro_noise_set_the_raw_imu_spread():
    """SIM_ACC1_RND 0.5 m/s/s and SIM_GYR1_RND 2 deg/s: the readings' spread (at rest,
    the truth constant) is theirs; at the defaults it is the models' few mG and mrad/s."""
    v = resting()
    fields = ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro")
    quiet = readings(v, "RAW_IMU", fields).std(axis=0)
    apply_param(v, "SIM_ACC1_RND", 0.5, {})
    apply_param(v, "SIM_GYR1_RND", 2.0, {})
    loud = readings(v, "RAW_IMU", fields).std(axis=0)
    band = 5.0 / math.sqrt(2.0 * N)
    acc_mg = 0.5 / G * 1000.0
    gyro_mrad = math.radians(2.0) * 1000.0
    assert loud[0:3] == pytest.approx([acc_mg] * 3, rel=band)
    assert loud[3:6] == pytest.approx([gyro_mrad] * 3, rel=band)
    assert all(quiet[0:3] < 0.2 * acc_mg) and all(quiet[3:6] < 0.2 * gyro_mrad)


def test_no_baro_noise_leaves_only_the_drift():
    """SIM_BARO_RND 0: consecutive readings of a resting vehicle (one period apart)
    differ only by the drift's random walk, baro_drift_m_s * sqrt(dt) per period; with
    the default 0.05 m noise they differ by about 0.07 m."""
    v = resting()
    step_sigma = DEFAULT.baro_drift_m_s * math.sqrt(DT)

    def height_steps() -> np.ndarray:
        p = readings(v, "SCALED_PRESSURE", ("press_abs",), n=200, every_s=DT)[:, 0]
        # the standard atmosphere's height of a pressure (hPa), m above sea level
        h = (1.0 - (p / 1013.25) ** (1.0 / 5.25588)) / 2.25577e-5
        return np.diff(h)

    noisy = height_steps()
    apply_param(v, "SIM_BARO_RND", 0.0, {})
    quiet = height_steps()
    assert np.abs(quiet).max() < 5.0 * step_sigma
    assert np.std(quiet) == pytest.approx(step_sigma, rel=5.0 / math.sqrt(2 * 199))
    assert np.std(noisy) > 20.0 * step_sigma


def test_a_compass_offset_moves_the_raw_imu_field_by_its_mgauss():
    v = resting()
    fields = ("xmag", "ymag", "zmag")
    before = readings(v, "RAW_IMU", fields)
    apply_param(v, "SIM_MAG1_OFS_X", 100.0, {})
    apply_param(v, "SIM_MAG1_OFS_Z", -40.0, {})
    after = readings(v, "RAW_IMU", fields)
    sigma = math.hypot(DEFAULT.mag_noise_gauss * 1000.0, 1.0 / math.sqrt(12.0))
    tol = 5.0 * sigma * math.sqrt(2.0 / N)
    shift = after.mean(axis=0) - before.mean(axis=0)
    assert shift == pytest.approx([100.0, 0.0, -40.0], abs=tol)


def fixes_in(v: Vehicle, seconds: float) -> int:
    """GPS fixes the models take over the next ``seconds`` (one look per period)."""
    count = 0
    for _ in range(int(round(seconds / DT))):
        v.step(v.t_s + DT)
        count += int(v.flight.sensing.latest_sample()[SAMPLE_GPS_VALID] > 0.5)
    return count


def test_the_gps_rate_acts_at_once():
    v = resting()
    assert fixes_in(v, 2.0) == 2 * DEFAULT.gps_rate_hz
    apply_param(v, "SIM_GPS1_HZ", 10.0, {})
    assert fixes_in(v, 2.0) == 20


def first_fusion_s(v: Vehicle) -> float:
    """Vehicle time (s) at which the filter fuses its first GPS fix."""
    while v.flight.sensing.fused[0] == 0:
        v.step(v.t_s + DT)
        assert v.t_s < 5.0, "no GPS fix fused in 5 s"
    return v.t_s


def test_the_gps_lag_takes_effect_at_start_up():
    """SIM_GPS1_LAG_MS set before the first period (a params file at start-up): the
    first fix, taken at 1 / SIM_GPS1_HZ = 0.2 s, reaches the filter the lag later."""
    for lag_ms in (120.0, 400.0):
        v = Vehicle(Flight(plant="full", controller="pid", sensors=DEFAULT,
                           rng=np.random.default_rng(1)), HOME)
        apply_param(v, "SIM_GPS1_LAG_MS", lag_ms, {})
        assert not [e for e in v.take_events() if e.text == params_sim.LAG_TEXT]
        assert first_fusion_s(v) == pytest.approx(0.2 + lag_ms / 1000.0, abs=1.5 * DT)


def test_a_gps_lag_change_in_flight_is_stored_for_the_next_start():
    """Once the filter runs, a new lag has no effect (the twin without it stays bit for
    bit the same) and a STATUSTEXT says when it will."""
    v, twin = resting(seed=4), resting(seed=4)
    apply_param(v, "SIM_GPS1_LAG_MS", 300.0, {})
    assert [e.text for e in v.take_events()] == [params_sim.LAG_TEXT]
    v.step(3.0)
    twin.step(3.0)
    assert np.array_equal(v.flight.sensing.nav, twin.flight.sensing.nav)
    assert np.array_equal(v.flight.sensing.samples, twin.flight.sensing.samples)


def test_with_ideal_sensing_they_are_stored_without_effect():
    v = resting(sensors=None)
    twin = resting(sensors=None)
    for spec in params_sim.specs():
        apply_param(v, spec.name, spec.maximum, {})
    assert v.flight.sensing is None and v.take_events() == []
    v.step(2.0)
    twin.step(2.0)
    assert np.array_equal(v.flight.x, twin.flight.x)
    assert Telemetry(v, HOME).build("RAW_IMU") is None


def test_the_models_read_what_the_parameters_say_before_any_flight():
    """Set at start-up (as ``apply_all`` does from a params file), the noise parameters
    are in the models from the first sample."""
    v = Vehicle(Flight(plant="full", controller="pid", sensors=DEFAULT,
                       rng=np.random.default_rng(2)), HOME)
    apply_param(v, "SIM_BARO_RND", 0.0, {})
    v.step(0.2)
    row = v.flight.sensing.latest_sample()
    # on the ground at home: the baro reads its drift alone, a 0.2 s random walk
    assert abs(row[SAMPLE_BARO]) < 5.0 * DEFAULT.baro_drift_m_s * math.sqrt(0.2)
