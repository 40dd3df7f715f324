"""Two-stage PSO tuning: step experiments, ITAE agreement, determinism, CLIs, gains files."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from autopilot.cli import step_response as step_response_cli
from autopilot.cli import tune as tune_cli
from autopilot.control import registry
from autopilot.control.gains import Gains, GainsFileError, default_gains, load_gains_file
from autopilot.flight.flight import Flight
from autopilot.flight.fly import fly_mission
from autopilot.mission.yaml_file import load_mission
from autopilot.tuning.bounds import default_bounds, stage_bounds
from autopilot.tuning.objective import stage_cost_fn
from autopilot.tuning.pso import PsoSettings
from autopilot.tuning.step_tests import (
    COMBINED,
    expand,
    experiment_costs,
    experiment_costs_flown,
    experiment_per_channel,
    make_experiment,
    stage_indices,
)
from autopilot.tuning.tune import TuneSettings, hand_gains, tune
from tests.support.logged_itae import logged_itae_per_channel

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
SHORT = PsoSettings(swarm_size=10, max_iterations=20)


def total_itae(gains: Gains, plant: str = "paper") -> float:
    """Eq. 40 over six channels, each from the stage that scores it (step-response total)."""
    return sum(experiment_per_channel(make_experiment(s, gains.controller, plant), gains)[0]
               for s in ("inner", "outer"))


@pytest.fixture(scope="module", params=["pid", "ibsm"])
def short_run(request):
    ctrl = request.param
    return ctrl, tune(TuneSettings(ctrl, pso=SHORT, seed=3, robust_plants=("full",)),
                      date="test")


def test_tuned_gains_beat_hand_gains(short_run):
    ctrl, result = short_run
    hand = hand_gains(ctrl)
    inner, outer = result.stages
    assert inner.cost_after < inner.cost_before
    assert outer.cost_after < outer.cost_before
    for st in (inner, outer):  # 20 iterations per PSO run: the first and one per widening
        rounds = 1 + len({w["after_iteration"] for w in st.widened})
        assert st.iterations == SHORT.max_iterations * rounds
    # the paper's figure of merit (Fig. 5: both stages' ITAE on the paper plant) drops
    assert total_itae(result.gains) < total_itae(hand)
    # and the robustness test on the full plant neither diverges nor gets worse than the
    # objective allows (it is part of each stage's cost)
    combined = experiment_per_channel(make_experiment(COMBINED, ctrl, "full"), result.gains)[0]
    assert combined < inner.cost_after + outer.cost_after
    # only the stages' channels moved; everything stays inside each stage's final search
    # range, and a gain outside the default box got there through a recorded widening
    tuned, start = result.gains.as_array(), hand.as_array()
    moved = np.flatnonzero(tuned != start)
    searched = np.concatenate([stage_indices(ctrl, s) for s in ("inner", "outer")])
    assert set(moved) <= set(searched)
    for st in result.stages:
        b = stage_bounds(ctrl, st.stage)
        values = tuned[stage_indices(ctrl, st.stage)]
        lo, hi = (np.array(v) for v in zip(*st.search_range.values(), strict=True))
        assert np.all((lo <= values) & (values <= hi))
        widened = {w["gain"] for w in st.widened}
        for name, v, a, z in zip(st.search_range, values, b.lower, b.upper, strict=True):
            assert a <= v <= z or name in widened


def test_tuning_header_records_the_run(short_run):
    ctrl, result = short_run
    h = result.gains.tuning
    assert h["method"] == "pso" and h["controller"] == ctrl and h["plant"] == "paper"
    assert h["seed"] == 3 and h["date"] == "test" and h["robust_plants"] == ["full"]
    assert h["pso"]["swarm_size"] == 10 and h["pso"]["max_iterations"] == 20
    inner = h["stages"]["inner"]
    assert inner["iterations"] == 20 * (1 + len({w["after_iteration"]
                                                 for w in inner["widened"]}))
    assert h["max_widenings"] == 4 and isinstance(h["at_bound"], list)
    assert h["stages"]["outer"]["stop_reason"] == "max_iterations"
    assert h["stages"]["inner"]["cost_after"] < h["stages"]["inner"]["cost_before"]
    assert h["particle_steps_per_s"] > 0
    assert h["steps"]["alt_step_m"] == 1.0


def test_same_seed_same_result_other_seed_differs():
    s = PsoSettings(swarm_size=4, max_iterations=3)
    a = tune(TuneSettings("pid", pso=s, seed=7, stages=("inner",)))
    b = tune(TuneSettings("pid", pso=s, seed=7, stages=("inner",)))
    c = tune(TuneSettings("pid", pso=s, seed=8, stages=("inner",)))
    assert a.gains == b.gains
    assert a.stages[0].cost_after == b.stages[0].cost_after
    assert a.gains != c.gains


@pytest.mark.parametrize("plant", ["paper", "full"])
@pytest.mark.parametrize("ctrl", registry.names())
@pytest.mark.parametrize("stage", ["inner", "outer"])
def test_kernel_itae_matches_itae_py_on_logged_run(plant, ctrl, stage):
    exp = make_experiment(stage, ctrl, plant)
    gains = default_gains(ctrl)
    per_py = logged_itae_per_channel(exp, gains)
    cost, per_kernel = experiment_per_channel(exp, gains)
    np.testing.assert_allclose(per_kernel, per_py, rtol=1e-9, atol=1e-12)
    assert cost == pytest.approx(float(exp.weights @ per_py), rel=1e-9)
    # batch_itae over a swarm: each row equals its own single run
    swarm = np.vstack((gains.as_array(), 0.7 * gains.as_array()))
    batch = experiment_costs(exp, swarm)
    assert batch[0] == pytest.approx(cost, rel=1e-12)
    single = experiment_per_channel(exp, Gains.from_vector(ctrl, swarm[1]))[0]
    assert batch[1] == pytest.approx(single, rel=1e-12)
    assert batch[0] != batch[1]


def test_stage_cost_maps_sub_vector_and_pickles():
    hand = default_gains("ibsm")
    fn = stage_cost_fn("outer", "ibsm", hand)
    idx = stage_indices("ibsm", "outer")
    assert list(idx) == list(range(8))  # x and y: 4 terms each, first in the 24-vector
    sub = np.vstack((hand.as_array()[idx], 2.0 * hand.as_array()[idx]))
    full = expand(sub, hand.as_array(), idx)
    np.testing.assert_array_equal(full[1, 8:], hand.as_array()[8:])
    exp = make_experiment("outer", "ibsm")
    np.testing.assert_allclose(fn(sub), experiment_costs(exp, full))
    again = pickle.loads(pickle.dumps(fn))
    np.testing.assert_array_equal(again(sub), fn(sub))


def test_non_finite_runs_get_the_finite_penalty():
    exp = make_experiment("inner", "pid")
    good = default_gains("pid").as_array()
    bad = good.copy()
    bad[9] = np.nan  # roll kp: the control law's command turns non-finite
    costs = experiment_costs(exp, np.vstack((good, bad)))
    assert costs[1] == exp.penalty and np.isfinite(costs[1])
    assert costs[0] < 10.0


def test_default_bounds_contain_the_hand_gains():
    """The starting box holds the hand gains; the shipped gains may lie outside it, in
    the widened ranges their header records (tests/test_shipped_tuning.py)."""
    for ctrl, hand in ((c, hand_gains(c)) for c in registry.names()):
        for s in ("inner", "outer"):
            assert stage_bounds(ctrl, s).contains(hand.as_array()[stage_indices(ctrl, s)])
    assert default_bounds("pid", "roll", "kp") == default_bounds("pid", "pitch", "kp")


@pytest.mark.parametrize("argv, words", [
    (["--controller", "foo"], "unknown controller 'foo'"),
    (["--controller", "pid", "--swarm", "0"], "--swarm must be >= 1"),
    (["--controller", "pid", "--iterations", "0"], "--iterations must be >= 1"),
    (["--controller", "pid", "--stage", "middle"], "unknown stage 'middle'"),
    (["--controller", "pid", "--bound", "roll.kp=50:5"], "inverted"),
    (["--controller", "pid", "--bound", "roll.lambda=1:5"], "unknown gain 'roll.lambda'"),
    (["--controller", "pid", "--bound", "roll.kp"], "expected CH.TERM=LO:HI"),
    (["--controller", "pid", "--patience", "0"], "--patience must be >= 1"),
    (["--controller", "pid", "--plant", "moon"], "unknown plant 'moon'"),
    (["--swarm", "3"], "required: --controller"),
])
def test_tune_cli_bad_options_exit_2(argv, words, capsys):
    assert tune_cli.main(argv) == 2
    err = capsys.readouterr().err
    assert words in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_step_response_cli_bad_options_exit_2(capsys, tmp_path):
    assert step_response_cli.main(["--controller", "lqr"]) == 2
    assert "unknown controller 'lqr'" in capsys.readouterr().err
    assert step_response_cli.main(["--gains", str(tmp_path / "none.yaml")]) == 2
    assert "no such gains file" in capsys.readouterr().err


def test_tune_cli_writes_gains_that_fly_a_mission(tmp_path, capsys):
    out = tmp_path / "pid.yaml"
    rc = tune_cli.main(["--controller", "pid", "--swarm", "4", "--iterations", "3",
                        "--patience", "2", "--seed", "1", "--quiet", "--json",
                        "--out", str(out)])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["cost_after"]) == {"inner", "outer"}
    assert doc["iterations_run"] == sum(s["iterations"] for s in doc["stages"].values())
    assert doc["particle_steps_per_s"] > 0
    for stage in ("inner", "outer"):
        assert doc["cost_after"][stage] <= doc["cost_before"][stage]
    gains = load_gains_file(out)
    assert set(gains) == {"pid"} and gains["pid"].tuning["method"] == "pso"
    flight = Flight(plant="paper", controller="pid", gains=dict(gains))
    rec = fly_mission(load_mission(MISSIONS / "point_to_point.yaml"), flight)
    assert rec.completed
    assert rec.metrics()["max_error_m"] < 0.5


def test_step_response_cli_table_json_and_plot(tmp_path, capsys):
    png = tmp_path / "steps.png"
    assert step_response_cli.main(["--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "total" in text and "pid" in text and "ibsm" in text
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    assert step_response_cli.main(["--controller", "pid", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    pid = doc["controllers"]["pid"]
    assert set(pid["itae"]) == {"x", "y", "z", "roll", "pitch", "yaw"}
    assert pid["total"] == pytest.approx(total_itae(default_gains("pid")), rel=1e-9)


def test_workers_give_the_same_result_as_in_process():
    s = PsoSettings(swarm_size=6, max_iterations=3)
    one = tune(TuneSettings("ibsm", pso=s, seed=2, stages=("outer",), workers=1))
    two = tune(TuneSettings("ibsm", pso=s, seed=2, stages=("outer",), workers=2))
    assert one.gains == two.gains
    assert two.gains.tuning["workers"] == 2


def test_robust_cost_adds_the_full_plant_stage_and_combined_tests():
    hand = hand_gains("pid")
    fn = stage_cost_fn("inner", "pid", hand, robust_plants=("full",))
    kinds = [(e.stage, e.plant) for e in fn.keywords["exps"]]
    assert kinds == [("inner", "paper"), ("inner", "full"), (COMBINED, "full")]
    combined = fn.keywords["exps"][2]
    assert combined.cs[6] == 1.0  # outer loop on
    assert list(combined.weights) == [1.0] * 6
    assert combined.ref[0, 0] == 1.0 and combined.ref[0, 2] == -6.0
    sub = hand.as_array()[stage_indices("pid", "inner")][None, :]
    parts = sum(experiment_costs(e, hand.as_array()[None, :])[0] for e in fn.keywords["exps"])
    assert fn(sub)[0] == pytest.approx(parts, rel=1e-12)


@pytest.mark.parametrize("plant", ["paper", "full"])
def test_itae_ceiling_stops_a_run_above_it_and_leaves_others_exact(plant):
    exp = make_experiment("inner", "ibsm", plant)
    g = default_gains("ibsm").as_array()
    swarm = np.vstack((g, 0.6 * g))
    exact, flown_all = experiment_costs_flown(exp, swarm)
    assert flown_all == 2 * exp.periods
    ceiling = np.array([2.0 * exact[0], 0.5 * exact[1]])
    got, flown = experiment_costs_flown(exp, swarm, ceiling)
    assert got[0] == exact[0]  # below its ceiling: bit-for-bit the full cost
    assert ceiling[1] < got[1] <= exact[1]  # cut short: a lower bound above the ceiling
    assert exp.periods < flown < 2 * exp.periods


def test_tuning_with_ceilings_is_identical_to_without():
    s = PsoSettings(swarm_size=8, max_iterations=12)
    runs = [tune(TuneSettings("ibsm", pso=s, seed=5, robust_plants=("full",), ceilings=c),
                 date="test") for c in (True, False)]
    assert runs[0].gains.values == runs[1].gains.values
    for a, b in zip(runs[0].stages, runs[1].stages, strict=True):
        assert a.cost_after == b.cost_after
        np.testing.assert_array_equal(a.history, b.history)
        assert a.periods_flown < b.periods_flown == b.evaluations * b.periods_per_evaluation
        assert 0.0 < a.pruned_fraction < 1.0 and b.pruned_fraction == 0.0


@pytest.mark.parametrize("ctrl", registry.names())
def test_shipped_gains_are_pso_tuned_and_beat_the_hand_gains(ctrl):
    """The shipped gains are the PSO's (paper plant, Table 1 swarm and iterations, run to
    the stop rule) and their step-test ITAE is lower than the hand gains' on both plants."""
    shipped = default_gains(ctrl)
    head = shipped.tuning
    assert head["method"] == "pso" and head["controller"] == ctrl
    assert head["plant"] == "paper" and head["seed"] == head["seed_study"]["best_seed"]
    assert head["pso"]["swarm_size"] == 30 and head["pso"]["max_iterations"] == 1000
    for stage in ("inner", "outer"):
        st = head["stages"][stage]
        assert st["cost_after"] < st["cost_before"]
        assert st["stop_reason"] in ("patience", "max_iterations")
    for plant in ("paper", "full"):
        assert total_itae(shipped, plant) < total_itae(hand_gains(ctrl), plant)


def test_gains_file_is_parsed_once_and_read_again_after_it_changes(tmp_path):
    """``load_gains_file_once`` (what ``default_gains`` and so every Flight uses) gives the
    parsed file until the file changes, then the new values."""
    from autopilot.control.gains import gains_to_yaml, load_gains_file_once

    path = tmp_path / "g.yaml"
    hand = default_gains("pid")
    path.write_text(gains_to_yaml(hand))
    first = load_gains_file_once(path)
    assert first["pid"] == load_gains_file(path)["pid"]
    assert load_gains_file_once(path) is first            # not parsed again
    changed = hand.replace("x", "kp", 12.3457)  # a longer text: the size changes too
    path.write_text(gains_to_yaml(changed))
    again = load_gains_file_once(path)
    assert again["pid"].get("x", "kp") == 12.3457
    assert again["pid"] == load_gains_file(path)["pid"]
    path.unlink()
    with pytest.raises(GainsFileError, match="no such gains file"):
        load_gains_file_once(path)
