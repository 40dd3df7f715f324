"""Flights on estimates (`--sensors realistic`): the paper's missions, the switch, the
sensors file, and a flight in chunks equal to the flight in one."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from autopilot.cli import fly as fly_cli
from autopilot.control import registry
from autopilot.control.layout import REF_SIZE
from autopilot.flight.flight import Flight
from autopilot.flight.fly import fly_mission
from autopilot.flight.record_metrics import flight_metrics
from autopilot.flight.sensing import NORMALS_BLOCK, SensingState
from autopilot.mission.yaml_file import load_mission
from sim.sensor_models import NORMALS_PER_STEP
from sim.sensor_params import SensorParams

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
PAPER_MISSIONS = ("point_to_point", "square", "figure_eight_pid", "figure_eight_ibsm")
RMS_MAX_M = 0.25


@pytest.mark.timeout(900)
@pytest.mark.parametrize("plant", ["paper", "full"])
@pytest.mark.parametrize("ctrl", registry.names())
def test_the_paper_missions_fly_on_estimates(ctrl, plant):
    """Every controller, both plants, the four paper missions with realistic sensors:
    complete, the true position within 0.25 m rms of the reference; the estimator's own
    error reported beside it."""
    for stem in PAPER_MISSIONS:
        f = Flight(plant=plant, controller=ctrl, sensors=SensorParams(),
                   rng=np.random.default_rng(7))
        rec = fly_mission(load_mission(MISSIONS / f"{stem}.yaml"), f)
        m = flight_metrics(rec, f.params.limits, f.params.control_dt_s)
        assert m["completed"], (stem, m["stop_reason"])
        assert m["rms_error_m"] <= RMS_MAX_M, (stem, m["rms_error_m"])
        assert m["sensors"] == "realistic"
        assert 0.0 < m["estimate_rms_error_m"] < RMS_MAX_M


def test_a_sensed_flight_in_chunks_is_the_flight_in_one():
    def fly(chunks: int) -> tuple[np.ndarray, np.ndarray]:
        f = Flight(plant="full", controller="pid", sensors=SensorParams(),
                   rng=np.random.default_rng(3))
        f.place(0.0, 0.0, 5.0, 0.0)
        ref = np.zeros((3000, REF_SIZE))
        ref[:, 0], ref[:, 2] = 2.0, -5.0
        logs, ests = [], []
        for part in np.array_split(ref, chunks):
            r = f.advance(part)
            logs.append(r.log)
            ests.append(r.estimate)
        return np.concatenate(logs), np.concatenate(ests)

    one, est_one = fly(1)
    many, est_many = fly(7)
    np.testing.assert_array_equal(one, many)
    np.testing.assert_array_equal(est_one, est_many)
    assert est_one.shape == (3000, 10)
    assert abs(one[-1, 0] - 2.0) < 0.3                 # it flew the step, on estimates


def test_the_noise_periods_not_flown_are_the_next_ones_drawn():
    """The draws a flight uses, whatever its chunks and early stops, are the generator's
    stream in order: the oracle is one draw of them all from a generator of the seed."""
    state = SensingState.create(SensorParams(), np.random.default_rng(8), 0.002)
    got = []
    for n, used in ((10, 10), (300, 120), (5, 0), (NORMALS_BLOCK + 7, NORMALS_BLOCK)):
        block = state.normals(n)
        assert block.shape == (n, NORMALS_PER_STEP)
        got.append(block[:used].copy())
        state.keep_unused(block, used)
    got = np.concatenate(got)
    want = np.random.default_rng(8)
    SensingState.create(SensorParams(), want, 0.002)  # the turn-on biases' draws
    np.testing.assert_array_equal(got, want.standard_normal((got.shape[0], NORMALS_PER_STEP)))


def test_ideal_sensing_has_no_estimate_and_says_so(capsys):
    argv = [str(MISSIONS / "square.yaml"), "--json"]
    assert fly_cli.main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sensors"] == "ideal" and doc["estimate_rms_error_m"] is None


@pytest.mark.parametrize("text,words", [
    ("gyro_noise_rad_s: -1\n", "gyro_noise_rad_s must be >= 0"),
    ("gyro_nois_rad_s: 0.1\n", "unknown key 'gyro_nois_rad_s'"),
    ("gps_lag_s: .nan\n", "'gps_lag_s' must be finite"),
    ("gps_rate_hz: fast\n", "'gps_rate_hz' must be a number"),
])
def test_a_bad_sensors_file_is_refused_naming_file_and_key(tmp_path, capsys, text, words):
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    assert fly_cli.main([str(MISSIONS / "square.yaml"), "--sensors", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and words in err


def test_a_sensors_file_sets_only_its_keys(tmp_path, capsys):
    """A file with a quieter GPS: the same flight's estimate is closer to the truth than
    with the defaults."""
    path = tmp_path / "quiet_gps.yaml"
    path.write_text("gps_pos_std_h_m: 0.03\ngps_rate_hz: 10\n")
    argv = [str(MISSIONS / "square.yaml"), "--plant", "full", "--controller", "ibsm",
            "--json", "--sensors"]
    docs = []
    for sensors in ("realistic", str(path)):
        assert fly_cli.main([*argv, sensors]) == 0
        docs.append(json.loads(capsys.readouterr().out))
    default, quiet = docs
    assert default["sensors"] == quiet["sensors"] == "realistic"
    assert quiet["completed"] and default["completed"]
    assert quiet["estimate_rms_error_m"] < 0.5 * default["estimate_rms_error_m"]
