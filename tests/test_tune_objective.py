"""The tuning objectives: the paper's step tests, and the robust one that adds flights
in wind; checked against the vehicle's own flight code and a direct ITAE."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from autopilot.cli import tune as tune_cli
from autopilot.control.gains import default_gains, load_gains_file
from autopilot.flight.closed_loop import LOG_POS
from autopilot.flight.flight import Flight
from autopilot.metrics.itae import itae_per_channel
from autopilot.tuning.disturbances import (
    DISTURBANCE_WEIGHT,
    ROBUST_CASES,
    disturbance_experiment,
    disturbances_for,
)
from autopilot.tuning.objective import stage_cost_fn, stage_experiments
from autopilot.tuning.step_tests import (
    StepSettings,
    experiment_costs,
    experiment_per_channel,
    fly_step,
    make_experiment,
    stage_indices,
)
from sim.environment import wind_from_speed
from sim.params import SimParams


def test_the_paper_objective_is_the_step_tests_in_still_air():
    for stage in ("inner", "outer"):
        exps = stage_experiments(stage, "pid", robust_plants=("full",), objective="paper")
        assert [e.stage for e in exps][0] == stage
        assert all(not np.any(e.wind) for e in exps)
        assert disturbances_for("paper", stage) == ()


def test_the_robust_objective_adds_the_wind_cases_to_both_stages():
    for stage in ("inner", "outer"):
        paper = stage_experiments(stage, "pid", robust_plants=("full",), objective="paper")
        robust = stage_experiments(stage, "pid", robust_plants=("full",), objective="robust")
        for a, b in zip(paper, robust[:len(paper)], strict=True):   # the paper first
            assert (a.stage, a.plant) == (b.stage, b.plant)
            np.testing.assert_array_equal(a.ref, b.ref)
        extra = robust[len(paper):]
        assert [e.stage for e in extra] == [c.name for c in ROBUST_CASES]
        for e, case in zip(extra, ROBUST_CASES, strict=True):
            assert e.plant == "full" and e.cs[6] == 1.0        # outer loop on
            assert list(e.weights) == [DISTURBANCE_WEIGHT] * 3 + [0.0] * 3
            assert e.wind.shape == (e.ref.shape[0], 3)
            mean = np.linalg.norm(e.wind.mean(axis=0))
            assert mean == pytest.approx(case.wind_m_s, rel=0.25)
    with pytest.raises(ValueError, match="unknown objective"):
        disturbances_for("windy", "outer")


def test_a_case_s_wind_depends_only_on_its_seed():
    case = ROBUST_CASES[0]
    a, b = (disturbance_experiment(case, "ibsm") for _ in range(2))
    np.testing.assert_array_equal(a.wind, b.wind)
    other = disturbance_experiment(replace(case, seed=case.seed + 1), "ibsm")
    assert not np.array_equal(a.wind, other.wind)
    assert case.header()["dir_deg"] == pytest.approx(case.direction_deg(), abs=1e-3)


@pytest.mark.parametrize("case", ROBUST_CASES, ids=lambda c: c.name)
@pytest.mark.parametrize("ctrl", ["pid", "ibsm", "se3"])
def test_a_wind_case_flies_as_the_vehicle_s_flight_and_scores_eq_40(case, ctrl):
    """Oracle 1: the same wind (gusts from the same seed) through ``Flight``, the code
    `autopilot fly` and the live vehicle fly, from the same hover.  Oracle 2: eq. 40
    over the logged position error, by ``metrics.itae``."""
    exp = disturbance_experiment(case, ctrl)
    gains = default_gains(ctrl)
    t, log = fly_step(exp, gains)
    params = SimParams()
    env = replace(wind_from_speed(case.wind_m_s, case.direction_deg(), case.gust_fraction),
                  drag_n_per_m_s=params.environment.drag_n_per_m_s)
    flight = Flight(plant="full", controller=ctrl, params=replace(params, environment=env),
                    gains={ctrl: gains}, rng=np.random.default_rng(case.seed))
    flight.place(0.0, 0.0, StepSettings().hover_alt_m, 0.0)
    own = flight.advance(exp.ref).log
    np.testing.assert_allclose(own[:, LOG_POS:LOG_POS + 3], log[:, LOG_POS:LOG_POS + 3],
                               atol=1e-9)
    err = log[:, LOG_POS:LOG_POS + 3] - exp.ref[:, 0:3]
    per_py = itae_per_channel(np.concatenate(([0.0], t)), np.vstack((np.zeros(3), err)))
    cost, per_kernel = experiment_per_channel(exp, gains)
    np.testing.assert_allclose(per_kernel[:3], per_py, rtol=1e-9, atol=1e-12)
    assert cost == pytest.approx(DISTURBANCE_WEIGHT * float(per_py.sum()), rel=1e-9)
    assert cost > 0.0


def test_the_robust_stage_cost_is_the_paper_cost_plus_the_wind_cases():
    gains = default_gains("pid")
    sub = gains.as_array()[stage_indices("pid", "outer")][None, :]
    paper = stage_cost_fn("outer", "pid", gains, robust_plants=("full",), objective="paper")
    robust = stage_cost_fn("outer", "pid", gains, robust_plants=("full",), objective="robust")
    wind = sum(experiment_costs(disturbance_experiment(c, "pid"), gains.as_array()[None, :])[0]
               for c in ROBUST_CASES)
    assert robust(sub)[0] == pytest.approx(paper(sub)[0] + wind, rel=1e-12)
    step = experiment_costs(make_experiment("outer", "pid"), gains.as_array()[None, :])[0]
    assert paper(sub)[0] > step                 # the full plant's tests are in both


@pytest.mark.parametrize("objective", ["paper", "robust"])
def test_the_gains_file_records_the_objective_and_its_cases(objective, tmp_path, capsys):
    out = tmp_path / "ibsm.yaml"
    argv = ["--controller", "ibsm", "--stage", "outer", "--swarm", "4", "--iterations", "2",
            "--seed", "1", "--quiet", "--out", str(out), "--objective", objective, "--json"]
    assert tune_cli.main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    head = load_gains_file(out)["ibsm"].tuning
    assert head["objective"] == objective
    cases = head["disturbances"]["outer"]
    if objective == "paper":
        assert cases == []
    else:
        assert [c["name"] for c in cases] == [c.name for c in ROBUST_CASES]
        assert all(c["weight"] == DISTURBANCE_WEIGHT and c["plant"] == "full"
                   for c in cases)
    assert doc["gains"]


def test_tune_refuses_an_unknown_objective(capsys):
    assert tune_cli.main(["--controller", "pid", "--objective", "windy"]) == 2
    assert "unknown --objective 'windy' (paper or robust)" in capsys.readouterr().err
