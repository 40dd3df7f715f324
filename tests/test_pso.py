"""Tests for the generic PSO (autopilot/tuning/pso.py)."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.tuning.pso import Bounds, PsoProgress, PsoSettings, minimise

DIM = 5
BOX = Bounds(lower=np.full(DIM, -5.0), upper=np.full(DIM, 5.0))
# Clerc's constriction-equivalent constants, a well-known setting that converges tightly.
CLERC = {"w_max": 0.7298, "w_min": 0.7298, "c1": 1.49618, "c2": 1.49618}


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum(x**2, axis=1)


def rosenbrock(x: np.ndarray) -> np.ndarray:
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


class Recorder:
    """Batch cost wrapper that keeps every swarm it was asked to evaluate."""

    def __init__(self, fn) -> None:
        self.fn = fn
        self.batches: list[np.ndarray] = []

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.batches.append(x.copy())
        return self.fn(x)


def test_sphere_5d_paper_settings() -> None:
    # Table 1 constants, 300 iterations: tolerance best cost < 1e-8.
    rec = Recorder(sphere)
    res = minimise(rec, BOX, PsoSettings(max_iterations=300), np.random.default_rng(0))
    assert res.best_cost < 1e-8
    assert np.all(np.abs(res.best_position) < 1e-4)
    assert res.iterations_run == 300
    assert res.evaluations == 300 * 30
    assert res.stopped_reason == "max_iterations"
    assert res.history_best_cost.shape == (300,)
    assert np.all(np.diff(res.history_best_cost) <= 0.0)  # global best never worsens
    assert res.history_best_cost[-1] == res.best_cost
    assert len(rec.batches) == 300 and all(b.shape == (30, DIM) for b in rec.batches)
    assert all(np.all(BOX.contains(b)) for b in rec.batches)
    assert sphere(res.best_position[None])[0] == pytest.approx(res.best_cost)


def test_rosenbrock_5d_converges() -> None:
    # 3000 iterations with constriction constants: cost < 1e-3 and |x - 1| < 5e-2.
    settings = PsoSettings(max_iterations=3000, **CLERC)
    res = minimise(rosenbrock, BOX, settings, np.random.default_rng(0))
    assert res.best_cost < 1e-3
    assert np.all(np.abs(res.best_position - 1.0) < 5e-2)


def test_rosenbrock_5d_paper_settings_make_progress() -> None:
    # Table 1 constants converge slowly on Rosenbrock: 1000 iterations reach cost < 1.
    res = minimise(rosenbrock, BOX, PsoSettings(), np.random.default_rng(0))
    assert res.best_cost < 1.0
    assert res.history_best_cost[0] > 10.0 * res.best_cost


@pytest.mark.parametrize("boundary", ["reflect", "clamp"])
@pytest.mark.parametrize("fraction", [0.99, 1.0])
def test_minimum_near_or_on_upper_bound(boundary: str, fraction: float) -> None:
    target = fraction * BOX.upper
    rec = Recorder(lambda x: np.sum((x - target) ** 2, axis=1))
    settings = PsoSettings(max_iterations=400, boundary=boundary)
    res = minimise(rec, BOX, settings, np.random.default_rng(3))
    assert res.best_cost < 1e-8
    assert np.all(np.abs(res.best_position - target) < 1e-4)
    assert all(np.all(BOX.contains(b)) for b in rec.batches)


def test_log_scaled_dimensions() -> None:
    bounds = Bounds(
        lower=np.array([1e-3, 1e-2, -1.0]),
        upper=np.array([1e3, 1e2, 1.0]),
        log_scale=np.array([True, True, False]),
    )
    target = np.array([0.01, 50.0, 0.3])

    def cost(x: np.ndarray) -> np.ndarray:
        return (
            (np.log10(x[:, 0]) - np.log10(target[0])) ** 2
            + (np.log10(x[:, 1]) - np.log10(target[1])) ** 2
            + (x[:, 2] - target[2]) ** 2
        )

    rec = Recorder(cost)
    res = minimise(rec, bounds, PsoSettings(max_iterations=300), np.random.default_rng(1))
    assert res.best_cost < 1e-10
    np.testing.assert_allclose(res.best_position, target, rtol=1e-4, atol=1e-5)
    assert all(np.all(bounds.contains(b)) for b in rec.batches)


def test_log_scaled_initial_swarm_is_log_uniform() -> None:
    # Over [1e-3, 1e3] about half the particles start below 1 in log space; linear
    # sampling would put only ~0.1 % there.
    bounds = Bounds(np.array([1e-3]), np.array([1e3]), log_scale=np.array([True]))
    rec = Recorder(lambda x: x[:, 0])
    minimise(rec, bounds, PsoSettings(swarm_size=400, max_iterations=1), np.random.default_rng(2))
    below_one = np.mean(rec.batches[0][:, 0] < 1.0)
    assert 0.4 < below_one < 0.6


def test_inertia_follows_eq_39() -> None:
    # With c1 = c2 = 0 the velocity only decays by w each iteration, so successive
    # displacement ratios are w(k) = w_max - k (w_max - w_min) / max_iterations.
    bounds = Bounds(np.array([-1.0]), np.array([1.0]))
    settings = PsoSettings(swarm_size=1, max_iterations=5, c1=0.0, c2=0.0, w_max=0.9, w_min=0.4)
    rec = Recorder(lambda x: x[:, 0] ** 2)
    minimise(rec, bounds, settings, np.random.default_rng(4), initial=np.array([0.0]))
    xs = np.array([b[0, 0] for b in rec.batches])
    d = np.diff(xs)
    np.testing.assert_allclose(d[1:] / d[:-1], [0.7, 0.6, 0.5], rtol=1e-9)


def test_same_seed_identical_different_seed_differs() -> None:
    settings = PsoSettings(max_iterations=50)
    a = minimise(rosenbrock, BOX, settings, np.random.default_rng(7))
    b = minimise(rosenbrock, BOX, settings, np.random.default_rng(7))
    c = minimise(rosenbrock, BOX, settings, np.random.default_rng(8))
    np.testing.assert_array_equal(a.best_position, b.best_position)
    np.testing.assert_array_equal(a.history_best_cost, b.history_best_cost)
    assert a.best_cost == b.best_cost
    assert not np.array_equal(a.best_position, c.best_position)
    assert not np.array_equal(a.history_best_cost, c.history_best_cost)


def test_patience_stops_on_flat_cost() -> None:
    settings = PsoSettings(max_iterations=1000, patience=5)
    res = minimise(lambda x: np.ones(len(x)), BOX, settings, np.random.default_rng(0))
    assert res.stopped_reason == "patience"
    assert res.iterations_run == 6  # first iteration sets the reference, then 5 stale
    assert res.evaluations == 6 * 30
    assert res.history_best_cost.shape == (6,)


class Scheduled:
    """Batch cost whose value depends only on how many times it was called."""

    def __init__(self, value_at_call) -> None:
        self.value_at_call = value_at_call
        self.calls = 0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.calls += 1
        return np.full(len(x), self.value_at_call(self.calls))


def test_patience_counts_from_last_improvement() -> None:
    # Improves for 10 iterations, then flat: stops after 10 + patience iterations.
    cost = Scheduled(lambda k: 1.0 / min(k, 10))
    res = minimise(cost, BOX, PsoSettings(patience=7), np.random.default_rng(0))
    assert res.stopped_reason == "patience"
    assert res.iterations_run == 17
    assert res.best_cost == pytest.approx(0.1)


def test_patience_ignores_sub_tolerance_gains() -> None:
    # Relative gains of 1e-9 per iteration are below min_improvement = 1e-6.
    cost = Scheduled(lambda k: 1.0 - 1e-9 * k)
    settings = PsoSettings(patience=5, min_improvement=1e-6)
    res = minimise(cost, BOX, settings, np.random.default_rng(0))
    assert res.stopped_reason == "patience"
    assert res.iterations_run == 6


def test_patience_accumulates_small_gains() -> None:
    # 4e-7 per iteration passes the 1e-6 tolerance every third iteration, so patience 5
    # never runs out: the reference is the best at the last counted improvement.
    cost = Scheduled(lambda k: 1.0 - 4e-7 * k)
    settings = PsoSettings(max_iterations=60, patience=5, min_improvement=1e-6)
    res = minimise(cost, BOX, settings, np.random.default_rng(0))
    assert res.stopped_reason == "max_iterations"
    assert res.iterations_run == 60


def test_patience_stops_sphere_before_max_iterations() -> None:
    settings = PsoSettings(max_iterations=100_000, patience=100)
    res = minimise(sphere, BOX, settings, np.random.default_rng(0))
    assert res.stopped_reason == "patience"
    assert 100 < res.iterations_run < 100_000
    assert res.evaluations == 30 * res.iterations_run
    ref = res.history_best_cost[-101]
    assert res.history_best_cost[-1] >= ref - 1e-6 * abs(ref)


def test_no_patience_runs_to_max_iterations_on_flat_cost() -> None:
    res = minimise(
        lambda x: np.zeros(len(x)), BOX, PsoSettings(max_iterations=12), np.random.default_rng(0)
    )
    assert res.stopped_reason == "max_iterations"
    assert res.iterations_run == 12


def test_callback_reports_each_iteration() -> None:
    seen: list[PsoProgress] = []
    settings = PsoSettings(swarm_size=10, max_iterations=8)
    res = minimise(sphere, BOX, settings, np.random.default_rng(0), callback=seen.append)
    assert [p.iteration for p in seen] == list(range(1, 9))
    assert [p.evaluations for p in seen] == [10 * k for k in range(1, 9)]
    np.testing.assert_array_equal([p.best_cost for p in seen], res.history_best_cost)
    np.testing.assert_array_equal(seen[-1].best_position, res.best_position)


def test_initial_seeds_first_particle() -> None:
    start = np.array([0.5, -0.5, 1.0, 2.0, -3.0])
    rec = Recorder(sphere)
    minimise(rec, BOX, PsoSettings(max_iterations=2), np.random.default_rng(0), initial=start)
    np.testing.assert_allclose(rec.batches[0][0], start)
    # Seeding the optimum gives it at once.
    res = minimise(
        sphere, BOX, PsoSettings(max_iterations=1), np.random.default_rng(0), initial=np.zeros(DIM)
    )
    assert res.best_cost == 0.0


def test_initial_outside_bounds_rejected() -> None:
    with pytest.raises(ValueError, match="inside the bounds"):
        minimise(
            sphere,
            BOX,
            PsoSettings(max_iterations=1),
            np.random.default_rng(0),
            initial=np.full(DIM, 6.0),
        )
    with pytest.raises(ValueError, match="initial must have shape"):
        minimise(
            sphere,
            BOX,
            PsoSettings(max_iterations=1),
            np.random.default_rng(0),
            initial=np.zeros(DIM + 1),
        )


def test_non_finite_costs_are_penalised() -> None:
    # NaN for x0 > 0, inf for x1 > 0: the optimum of the remaining region is at -1.
    def cost(x: np.ndarray) -> np.ndarray:
        c = np.sum((x + 1.0) ** 2, axis=1)
        c[x[:, 0] > 0] = np.nan
        c[x[:, 1] > 0] = np.inf
        return c

    res = minimise(cost, BOX, PsoSettings(max_iterations=300), np.random.default_rng(0))
    assert np.isfinite(res.best_cost) and res.best_cost < 1e-8
    assert np.all(np.isfinite(res.history_best_cost))
    np.testing.assert_allclose(res.best_position, -1.0, atol=1e-4)


def test_all_non_finite_gives_penalty() -> None:
    settings = PsoSettings(max_iterations=3, nonfinite_cost=1e9)
    res = minimise(lambda x: np.full(len(x), np.nan), BOX, settings, np.random.default_rng(0))
    assert res.best_cost == 1e9


def test_wrong_cost_shape_rejected() -> None:
    with pytest.raises(ValueError, match="cost must return shape"):
        minimise(lambda x: np.sum(x), BOX, PsoSettings(max_iterations=1), np.random.default_rng(0))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"swarm_size": 0}, "swarm_size"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"w_min": 0.95}, "w_min"),
        ({"c1": -1.0}, "c1"),
        ({"c2": float("nan")}, "c2"),
        ({"velocity_clamp_fraction": 0.0}, "velocity_clamp_fraction"),
        ({"velocity_clamp_fraction": 1.5}, "velocity_clamp_fraction"),
        ({"boundary": "wrap"}, "boundary"),
        ({"patience": 0}, "patience"),
        ({"min_improvement": -1e-6}, "min_improvement"),
        ({"nonfinite_cost": float("inf")}, "nonfinite_cost"),
    ],
)
def test_invalid_settings_raise(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        PsoSettings(**kwargs)


@pytest.mark.parametrize(
    ("lower", "upper", "log_scale", "message"),
    [
        ([0.0, 0.0], [1.0], None, "same shape"),
        ([0.0, np.nan], [1.0, 1.0], None, "finite"),
        ([0.0, np.inf], [1.0, 1.0], None, "finite"),
        ([0.0, 2.0], [1.0, 1.0], None, "lower must be < upper"),
        ([0.0, 1.0], [1.0, 1.0], None, "lower must be < upper"),
        ([0.0, 1.0], [1.0, 2.0], [True, False], "log-scaled dimensions need lower > 0"),
        ([0.1, 1.0], [1.0, 2.0], [True], "log_scale must have shape"),
        ([], [], None, "non-empty"),
    ],
)
def test_invalid_bounds_raise(lower, upper, log_scale, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Bounds(
            np.array(lower, dtype=float),
            np.array(upper, dtype=float),
            None if log_scale is None else np.array(log_scale),
        )


def test_bounds_arrays_are_read_only_copies() -> None:
    lower = np.zeros(2)
    b = Bounds(lower, np.ones(2))
    lower[0] = 5.0
    assert b.lower[0] == 0.0
    with pytest.raises(ValueError):
        b.lower[0] = 1.0


def test_boundary_handling_reflects_or_clamps_never_wraps() -> None:
    from autopilot.tuning.pso import apply_boundary

    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 1.0])
    u = np.array([[1.3, -0.2, 0.5]])
    v = np.array([[0.5, -0.4, 0.1]])
    ur, vr = apply_boundary(u, v, lo, hi, "reflect")
    np.testing.assert_allclose(ur, [[0.7, 0.2, 0.5]])
    np.testing.assert_allclose(vr, [[-0.5, 0.4, 0.1]])
    uc, vc = apply_boundary(u, v, lo, hi, "clamp")
    np.testing.assert_allclose(uc, [[1.0, 0.0, 0.5]])
    np.testing.assert_allclose(vc, [[-0.5, 0.4, 0.1]])


class CeilingSphere:
    """Sphere cost that honours ceilings like the ITAE kernel: the sum over dimensions
    stops once it exceeds the row's ceiling, and that partial sum is returned."""

    def __init__(self) -> None:
        self.terms_added = 0
        self.ceilings_seen: list[np.ndarray] = []

    def __call__(self, x: np.ndarray, ceiling: np.ndarray | None = None) -> np.ndarray:
        ceil = np.full(len(x), np.inf) if ceiling is None else ceiling
        self.ceilings_seen.append(ceil.copy())
        out = np.empty(len(x))
        for i, row in enumerate(x):
            total = 0.0
            for v in row:
                total += v * v
                self.terms_added += 1
                if total > ceil[i]:
                    break
            out[i] = total
        return out


def test_ceilings_give_the_identical_run_with_less_work() -> None:
    settings = PsoSettings(swarm_size=12, max_iterations=60)
    exact = CeilingSphere()
    pruned = CeilingSphere()
    a = minimise(exact, BOX, settings, np.random.default_rng(4))
    b = minimise(pruned, BOX, settings, np.random.default_rng(4), ceilings=True)
    assert b.best_cost == a.best_cost
    np.testing.assert_array_equal(b.best_position, a.best_position)
    np.testing.assert_array_equal(b.history_best_cost, a.history_best_cost)
    assert pruned.terms_added < 0.9 * exact.terms_added
    # first iteration: no personal best yet; later: each particle's own best so far
    assert np.all(np.isinf(pruned.ceilings_seen[0]))
    assert np.all(np.isfinite(pruned.ceilings_seen[-1]))
    assert all(np.all(np.isinf(c)) for c in exact.ceilings_seen)
