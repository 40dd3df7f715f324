"""Bounds that do not decide the answer: adaptive widening and at-bound reporting."""

from __future__ import annotations

import json

import numpy as np
import pytest

from autopilot.cli import tune as tune_cli
from autopilot.control.gains import load_gains_file
from autopilot.tuning.bounds import (
    AT_BOUND_FRACTION,
    WIDEN_FACTOR,
    bound_hits,
    final_hits,
    stage_bounds,
    stage_gain_names,
    widening_search,
)
from autopilot.tuning.pso import Bounds, PsoSettings

PSO = PsoSettings(swarm_size=12, max_iterations=60)
NAMES = ["a.k", "b.k"]


def _quadratic(optimum: np.ndarray):
    """Batch cost with its minimum at ``optimum`` (log10 distance squared): an oracle
    independent of the tuner."""
    def cost(x: np.ndarray, ceiling: np.ndarray | None = None) -> np.ndarray:
        return np.sum((np.log10(x) - np.log10(optimum)) ** 2, axis=1)
    return cost


def _box() -> Bounds:
    return Bounds(np.array([1.0, 1.0]), np.array([4.0, 4.0]), np.ones(2, dtype=bool))


def test_bound_hits_within_two_percent_of_either_edge_on_the_log_scale():
    """Box [1, 4]: a factor 1.02 from an edge is on it, 1.021 is not, whatever the box."""
    assert AT_BOUND_FRACTION == 0.02
    b = _box()
    assert bound_hits(np.array([1.0199, 4.0 / 1.0199]), b) == [(0, "lower"), (1, "upper")]
    assert bound_hits(np.array([1.021, 4.0 / 1.021]), b) == []
    assert bound_hits(np.array([2.0, 2.0]), b) == []
    narrow = Bounds(np.array([1.0]), np.array([1.03]), np.ones(1, dtype=bool))
    assert bound_hits(np.array([1.014]), narrow) == [(0, "lower")]   # the nearer edge
    assert bound_hits(np.array([1.016]), narrow) == [(0, "upper")]


def test_a_side_widened_to_the_cap_is_on_a_bound_wherever_the_gain_ended():
    """A gain whose box side was widened the most times allowed ran away: it is on that
    bound even if the last round left it inside, unless the side sits on a declared
    limit."""
    b = Bounds(np.array([1.0 / 4 ** 4, 1.0]), np.array([4.0, 4.0]), np.ones(2, dtype=bool))
    widened = tuple({"gain": "a.k", "side": "lower", "from": 1.0, "to": 1.0 / 4 ** (i + 1),
                     "after_iteration": 10 * (i + 1)} for i in range(4))
    x = np.array([0.01, 2.0])   # a.k well inside its widened box, b.k in the middle
    none = np.zeros(2, bool)
    free = (np.zeros(2), np.full(2, np.inf))
    hits = final_hits(x, b, NAMES, none, free, widened, max_widenings=4)
    assert [(h.gain, h.side, h.fixed) for h in hits] == [("a.k", "lower", "cap")]
    assert "widened to the cap" in hits[0].text()
    assert final_hits(x, b, NAMES, none, free, widened[:3], max_widenings=4) == []
    x_low = np.array([1.0 / 4 ** 4, 2.0])
    limit = (np.array([1.0 / 4 ** 4, 0.0]), np.full(2, np.inf))  # the floor is declared
    hits = final_hits(x_low, b, NAMES, none, limit, widened, max_widenings=4)
    assert [(h.gain, h.fixed) for h in hits] == [("a.k", "physical")]


def test_an_optimum_outside_the_box_is_reached_by_widening():
    """Optimum 50 on a (above the box) and 0.1 on b (below): the bounds move out by
    WIDEN_FACTOR until the optimum is interior, and the result finds it."""
    opt = np.array([50.0, 0.1])
    s = widening_search(_quadratic(opt), _box(), NAMES, np.zeros(2, bool),
                        (np.zeros(2), np.full(2, np.inf)), PSO, np.random.default_rng(0),
                        np.array([[2.0, 2.0]]), False, max_widenings=6)
    np.testing.assert_allclose(s.result.best_position, opt, rtol=1e-3)
    assert bound_hits(s.result.best_position, s.bounds) == []
    assert s.bounds.upper[0] == pytest.approx(4.0 * WIDEN_FACTOR ** 2)   # 64 > 50
    assert s.bounds.lower[1] == pytest.approx(1.0 / WIDEN_FACTOR ** 2)   # 1/16 < 0.1
    sides = {(w["gain"], w["side"]) for w in s.widened}
    assert sides == {("a.k", "upper"), ("b.k", "lower")}
    assert s.iterations == sum(1 for _ in s.history) and s.iterations > PSO.max_iterations


def test_fixed_bounds_limits_and_the_widening_budget_stop_the_widening():
    opt = np.array([50.0, 0.1])
    fixed = np.array([True, False])           # a.k: a user --bound, never widened
    limits = (np.array([0.0, 0.3]), np.full(2, np.inf))   # b.k: a declared limit at 0.3
    s = widening_search(_quadratic(opt), _box(), NAMES, fixed, limits, PSO,
                        np.random.default_rng(1), np.array([[2.0, 2.0]]), False, 6)
    assert s.bounds.upper[0] == 4.0 and s.bounds.lower[1] == 0.3
    assert s.result.best_position[0] == pytest.approx(4.0, rel=0.01)
    assert s.result.best_position[1] == pytest.approx(0.3, rel=0.01)
    none = widening_search(_quadratic(opt), _box(), NAMES, np.zeros(2, bool),
                           (np.zeros(2), np.full(2, np.inf)), PSO,
                           np.random.default_rng(1), np.array([[2.0, 2.0]]), False, 0)
    assert none.widened == () and none.bounds.upper[0] == 4.0


def test_tight_bound_is_reported_in_table_json_header_and_a_warning(tmp_path, capsys):
    """A deliberately tight --bound (yaw.kd within +-0.8 % of 12): the tuned gain must end
    within 2 % of one of its bounds, which tune reports as fixed by the user."""
    out = tmp_path / "pid.yaml"
    argv = ["--controller", "pid", "--stage", "inner", "--swarm", "6", "--iterations", "4",
            "--seed", "2", "--quiet", "--out", str(out), "--bound", "yaw.kd=11.9:12.1"]
    assert tune_cli.main([*argv, "--json"]) == 0
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    hits = {h["gain"]: h for h in doc["at_bound"]}
    assert hits["yaw.kd"]["fixed"] == "user"
    assert hits["yaw.kd"]["bound"] in (11.9, 12.1)
    assert "warning: yaw.kd" in cap.err and "a --bound override" in cap.err
    row = next(r for r in doc["gains"] if r["gain"] == "yaw.kd")
    assert row["at_bound"] == hits["yaw.kd"]["side"] and (row["lower"], row["upper"]) == (
        11.9, 12.1)
    assert not any(w["gain"] == "yaw.kd" for w in doc["widened"])
    header = load_gains_file(out)["pid"].tuning
    assert any(h["gain"] == "yaw.kd" and h["fixed"] == "user" for h in header["at_bound"])
    assert tune_cli.main(argv) == 0                      # the table, without --json
    table = capsys.readouterr().out
    line = next(x for x in table.splitlines() if x.startswith("yaw.kd"))
    assert "BOUND (user)" in line


def test_cli_refuses_a_negative_widening_budget(capsys):
    assert tune_cli.main(["--controller", "pid", "--max-widenings", "-1"]) == 2
    assert "--max-widenings must be >= 0" in capsys.readouterr().err


def test_stage_gain_names_follow_the_stage_bounds_order():
    names = stage_gain_names("pid", "outer")
    assert names == ["x.kp", "x.ki", "x.kd", "y.kp", "y.ki", "y.kd"]
    assert stage_bounds("pid", "outer").dim == len(names)
