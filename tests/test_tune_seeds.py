"""Tuning over several PSO seeds: each seed's run, the spread and the kept best."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from autopilot.cli import tune as tune_cli
from autopilot.control.gains import Gains, default_gains, gains_to_yaml, load_gains_file
from autopilot.tuning.acceptance import (
    PLANTS,
    acceptance_failures,
    large_step_failures,
    step_failures,
)
from autopilot.tuning.bounds import stage_gain_names
from autopilot.tuning.pso import PsoSettings
from autopilot.tuning.seed_study import parse_seeds, seed_spread, tune_seeds
from autopilot.tuning.tune import TuneSettings, hand_gains, tune

TINY = TuneSettings("pid", stages=("inner",), pso=PsoSettings(swarm_size=5, max_iterations=3),
                    robust_plants=())


def test_parse_seeds_ranges_and_lists():
    assert parse_seeds("0-4") == (0, 1, 2, 3, 4)
    assert parse_seeds("1,5,9") == (1, 5, 9)
    assert parse_seeds("3, 7-8") == (3, 7, 8)
    for bad, words in (("4-2", "not a range"), ("a", "expected a list"),
                       ("1,1", "repeated"), ("-1", "expected a list"), ("", "expected")):
        with pytest.raises(ValueError, match=words):
            parse_seeds(bad)


@pytest.fixture(scope="module")
def study():
    return tune_seeds(TINY, (4, 1, 2), accept=None)


def test_each_seed_is_the_single_seed_run_and_the_best_is_the_lowest(study):
    assert [r.gains.tuning["seed"] for r in study.results] == [4, 1, 2]
    for r in study.results:
        alone = tune(dataclasses.replace(TINY, seed=r.gains.tuning["seed"]))
        assert alone.gains.values == r.gains.values
        assert alone.stages[0].cost_after == r.stages[0].cost_after
    costs = {r.gains.tuning["seed"]: r.stages[0].cost_after for r in study.results}
    assert len(set(costs.values())) > 1          # the seeds really differ
    best = min(costs, key=costs.get)
    assert study.spread["best_seed"] == best and study.best.tuning["seed"] == best
    assert study.best.values == study.best_result.gains.values
    assert study.spread["rejected"] == {} and not study.spread["none_accepted"]


def test_a_rejected_seed_is_not_kept_even_if_it_costs_least(study):
    """The acceptance check vetoes: the lowest-cost seed rejected, the next one is kept;
    every seed rejected, the lowest cost is kept and the study says none passed."""
    tuned = [r.gains for r in study.results]
    order = sorted(tuned, key=lambda g: g.tuning["stages"]["inner"]["cost_after"])
    first, second = order[0].tuning["seed"], order[1].tuning["seed"]
    spread = seed_spread(tuned, {first: ["overshoots"]})
    assert spread["best_seed"] == second and spread["rejected"] == {first: ["overshoots"]}
    assert not spread["none_accepted"]
    everyone = seed_spread(tuned, {g.tuning["seed"]: ["no"] for g in tuned})
    assert everyone["best_seed"] == first and everyone["none_accepted"]


def test_a_seed_with_a_gain_on_a_non_physical_bound_is_not_kept(study):
    tuned = [r.gains for r in study.results]
    first = min(tuned, key=lambda g: g.tuning["stages"]["inner"]["cost_after"])
    hit = {"gain": "yaw.ki", "side": "lower", "bound": 0.1, "value": 0.1, "fixed": "widenings"}
    marked = [Gains(g.controller, g.values, {**g.tuning, "at_bound": [hit]})
              if g is first else g for g in tuned]
    spread = seed_spread(marked)
    assert spread["best_seed"] != first.tuning["seed"]
    assert spread["rejected"] == {
        first.tuning["seed"]: ["yaw.ki on its lower search bound (widenings)"]}
    physical = [Gains(g.controller, g.values, {**g.tuning, "at_bound": [
        {**hit, "fixed": "physical"}]}) if g is first else g for g in tuned]
    assert seed_spread(physical)["best_seed"] == first.tuning["seed"]


def test_tune_seeds_keeps_the_lowest_cost_seed_that_flies_the_acceptance_check():
    seen = []

    def accept(gains):  # rejects the first seed it is shown, whatever its cost
        seen.append(gains.tuning["seed"])
        return ["rejected by the test"] if len(seen) == 1 else []

    out = tune_seeds(TINY, (4, 1), accept=accept)
    assert seen == [4, 1]
    assert out.spread["rejected"] == {4: ["rejected by the test"]}
    assert out.best.tuning["seed"] == 1


def test_acceptance_flags_an_overshooting_gain_set_and_the_shipped_steps_pass():
    bad = hand_gains("pid")
    bad = bad.replace("x", "kp", bad.get("x", "kp") * 4).replace("x", "kd",
                                                                 bad.get("x", "kd") / 4)
    why = acceptance_failures(bad, missions={})
    assert any("paper: the 1 m step overshoots" in w for w in why)
    for ctrl in ("pid", "ibsm", "se3"):
        for plant in PLANTS:
            gains = default_gains(ctrl)
            assert step_failures(gains, plant) + large_step_failures(gains, plant) == []


def test_spread_is_min_median_max_over_the_seeds(study):
    spread = study.spread
    names = stage_gain_names("pid", "inner")
    assert list(spread["gains"]) == names
    for name in names:
        ch, _, term = name.partition(".")
        v = np.array([r.gains.get(ch, term) for r in study.results])
        g = spread["gains"][name]
        assert g["min"] == pytest.approx(v.min(), rel=1e-5)
        assert g["median"] == pytest.approx(np.median(v), rel=1e-5)
        assert g["max"] == pytest.approx(v.max(), rel=1e-5)
        assert g["max_over_min"] == pytest.approx(v.max() / v.min(), rel=1e-5)
        assert g["best"] == pytest.approx(study.best.get(ch, term), rel=1e-5)
    costs = [r.stages[0].cost_after for r in study.results]
    c = spread["cost_spread"]["inner"]
    assert (c["min"], c["max"]) == (pytest.approx(min(costs), rel=1e-5),
                                    pytest.approx(max(costs), rel=1e-5))


def test_spread_from_gains_files_equals_the_in_memory_one(study, tmp_path):
    """Gains tuned separately (one file per seed) give the same report (the files keep
    six significant digits of each gain, hence the tolerance on the gains)."""
    files = []
    for r in study.results:
        path = tmp_path / f"pid_{r.gains.tuning['seed']}.yaml"
        path.write_text(gains_to_yaml(r.gains))
        files.append(load_gains_file(path)["pid"])
    from_files = seed_spread(files)
    for key in ("seeds", "best_seed", "total_cost", "cost_after", "cost_spread", "at_bound",
                "rejected", "none_accepted"):
        assert from_files[key] == study.spread[key]
    assert from_files["gains"].keys() == study.spread["gains"].keys()
    for name, g in from_files["gains"].items():
        assert g == pytest.approx(study.spread["gains"][name], rel=2e-5)
    with pytest.raises(ValueError, match="seed repeated"):
        seed_spread([files[0], files[0]])


def test_cli_seeds_writes_the_best_with_the_study_in_its_header(tmp_path, capsys):
    out = tmp_path / "best.yaml"
    argv = ["--controller", "pid", "--stage", "inner", "--swarm", "5", "--iterations", "3",
            "--robust-plant", "none", "--seeds", "1-2", "--quiet", "--out", str(out),
            "--no-acceptance"]
    assert tune_cli.main([*argv, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    spread = doc["seed_study"]
    assert spread["seeds"] == [1, 2]
    header = load_gains_file(out)["pid"].tuning
    assert header["seed"] == spread["best_seed"]
    assert header["seed_study"]["total_cost"] == {int(k): v for k, v in
                                                  spread["total_cost"].items()}
    assert doc["cost_after"]["inner"] == min(spread["total_cost"].values())
    assert tune_cli.main(argv) == 0
    text = capsys.readouterr().out
    assert text.startswith("seed 1: inner") and f"best seed {spread['best_seed']}" in text
    assert "max/min" in text and f"kept seed {spread['best_seed']}" in text


@pytest.mark.parametrize("extra, words", [(["--seed", "1", "--seeds", "1-2"], "not both"),
                                          (["--seeds", "2-1"], "not a range"),
                                          (["--seed", "-3"], "--seed must be >= 0"),
                                          (["--no-acceptance"], "goes with --seeds")])
def test_cli_refuses_bad_seed_options(extra, words, capsys):
    assert tune_cli.main(["--controller", "pid", *extra]) == 2
    assert words in capsys.readouterr().err
