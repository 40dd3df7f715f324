"""The tuner's swarm kernel on estimates: each row's cost is eq. 40 of the same flight
flown by the offline sensed loop, scored on the truth; rows share their noise."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from autopilot.control.gains import Gains, default_gains
from autopilot.tuning.step_tests import (
    StepSettings,
    experiment_costs,
    experiment_costs_flown,
    experiment_per_channel,
    make_experiment,
)
from sim.sensor_params import SensorParams
from tests.support.logged_itae import logged_itae_per_channel

pytestmark = pytest.mark.timeout(600)  # a cold kernel cache compiles the sensed kernels
STEPS = StepSettings(duration_s=4.0)


@pytest.mark.parametrize("stage", ["inner", "outer"])
def test_a_sensed_row_costs_the_itae_of_the_logged_sensed_flight(stage):
    exp = make_experiment(stage, "pid", "full", steps=STEPS, sensors=SensorParams(),
                          sensor_seed=4)
    gains = default_gains("pid")
    per_py = logged_itae_per_channel(exp, gains)
    cost, per_kernel = experiment_per_channel(exp, gains)
    np.testing.assert_allclose(per_kernel, per_py, rtol=1e-9, atol=1e-12)
    assert cost == pytest.approx(float(exp.weights @ per_py), rel=1e-9)
    ideal = make_experiment(stage, "pid", "full", steps=STEPS)
    ideal_cost, _ = experiment_per_channel(ideal, gains)
    assert cost != ideal_cost                       # the estimate is not the truth
    assert 0.5 * ideal_cost < cost < 3.0 * ideal_cost   # ... but close to it


def test_rows_share_their_noise_and_fly_alone_as_in_a_swarm():
    exp = make_experiment("outer", "pid", "full", steps=STEPS, sensors=SensorParams(),
                          sensor_seed=1)
    g = default_gains("pid").as_array()
    swarm = np.vstack((g, 0.8 * g, g))
    costs = experiment_costs(exp, swarm)
    assert costs[0] == costs[2] != costs[1]
    alone = experiment_per_channel(exp, Gains.from_vector("pid", swarm[1]))[0]
    assert costs[1] == pytest.approx(alone, rel=1e-12)
    other = make_experiment("outer", "pid", "full", steps=STEPS, sensors=SensorParams(),
                            sensor_seed=2)
    assert experiment_costs(other, g[None, :])[0] != costs[0]   # another noise draw
    again = pickle.loads(pickle.dumps(exp))                       # to Dask workers
    assert experiment_costs(again, g[None, :])[0] == costs[0]


def test_a_sensed_row_stops_at_its_ceiling_with_a_partial_cost_above_it():
    exp = make_experiment("outer", "pid", "full", steps=STEPS, sensors=SensorParams())
    g = default_gains("pid").as_array()[None, :]
    full, flown_full = experiment_costs_flown(exp, g)
    part, flown = experiment_costs_flown(exp, g, np.array([0.25 * full[0]]))
    assert flown_full == exp.periods and flown < exp.periods
    assert 0.25 * full[0] < part[0] <= full[0]


def test_a_non_finite_sensed_row_gets_the_penalty():
    exp = make_experiment("inner", "pid", "full", steps=STEPS, sensors=SensorParams())
    good = default_gains("pid").as_array()
    bad = good.copy()
    bad[9] = np.nan  # roll kp: the control law's command turns non-finite
    costs = experiment_costs(exp, np.vstack((good, bad)))
    assert costs[1] == exp.penalty and costs[0] < 10.0
