"""Generic, vectorised Particle Swarm Optimiser (paper eqs. 37-39, Table 1 defaults).

The paper gives only the update equations and the Table 1 constants. This module adds,
as docs/design.md section 4 asks, what the paper leaves out:

- search bounds per dimension, optionally log-scaled (searched in log10 space);
- a velocity clamp of ``velocity_clamp_fraction`` of each dimension's (search-space) range;
- boundary handling by reflection or clamping (never wrap-around), reversing the
  velocity component that crossed the bound;
- an early stop after ``patience`` iterations without a relative improvement of the
  global best ("tuning was stopped when there is no detected improvement");
- a large finite penalty in place of non-finite costs (diverged simulations);
- optional *ceilings*: the swarm's personal-best costs passed to the cost function, which
  may stop evaluating a particle once its cost is known to exceed its ceiling and return
  any value above it.  PSO only asks whether a cost beats the personal best, so the run
  is exactly the same; the tuner uses it to cut short step tests that are already worse.

Conventions: one *iteration* is one evaluation of the whole swarm followed by the
velocity (eq. 38) and position (eq. 37) updates. The position update uses the freshly
updated velocity (standard PSO; eq. 37 prints ``V^iter``). The inertia of iteration
``k = 1..max_iterations`` is ``w_max - k * (w_max - w_min) / max_iterations`` (eq. 39), so
it reaches ``w_min`` at the last iteration. ``r1`` and ``r2`` are drawn independently per
particle and dimension from U(0, 1). All randomness comes from the ``rng`` passed in.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

BoundaryMode = Literal["reflect", "clamp"]
StopReason = Literal["max_iterations", "patience"]


@dataclass(frozen=True)
class PsoSettings:
    """PSO constants. Defaults are the paper's Table 1 plus the additions above.

    ``min_improvement`` is relative: the global best counts as improved when it drops
    below ``reference - min_improvement * |reference|``, where ``reference`` is the best
    cost at the last counted improvement (so many sub-tolerance gains still add up).
    ``patience`` stops after that many iterations without a counted improvement. With the
    Table 1 constants the early, high-inertia iterations can stall for 50-100 iterations
    before the swarm contracts (5-D sphere, 1000 iterations), so a small patience stops
    too early; scale it with ``max_iterations``. ``nonfinite_cost`` replaces NaN/inf costs.
    """

    swarm_size: int = 30
    max_iterations: int = 1000
    c1: float = 2.0
    c2: float = 2.0
    w_max: float = 0.9
    w_min: float = 0.4
    velocity_clamp_fraction: float = 0.2
    boundary: BoundaryMode = "reflect"
    patience: int | None = None
    min_improvement: float = 1e-6
    nonfinite_cost: float = 1e12

    def __post_init__(self) -> None:
        if not isinstance(self.swarm_size, int | np.integer) or self.swarm_size < 1:
            raise ValueError(f"swarm_size must be an integer >= 1, got {self.swarm_size!r}")
        if not isinstance(self.max_iterations, int | np.integer) or self.max_iterations < 1:
            raise ValueError(f"max_iterations must be an integer >= 1, got {self.max_iterations!r}")
        for name in ("c1", "c2", "w_max", "w_min", "min_improvement"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        if self.w_min > self.w_max:
            raise ValueError(f"w_min ({self.w_min}) must be <= w_max ({self.w_max})")
        if not np.isfinite(self.velocity_clamp_fraction) or not (
            0.0 < self.velocity_clamp_fraction <= 1.0
        ):
            raise ValueError(
                f"velocity_clamp_fraction must be in (0, 1], got {self.velocity_clamp_fraction!r}"
            )
        if self.boundary not in ("reflect", "clamp"):
            raise ValueError(f"boundary must be 'reflect' or 'clamp', got {self.boundary!r}")
        if self.patience is not None and (
            not isinstance(self.patience, int | np.integer) or self.patience < 1
        ):
            raise ValueError(f"patience must be None or an integer >= 1, got {self.patience!r}")
        if not np.isfinite(self.nonfinite_cost):
            raise ValueError(f"nonfinite_cost must be finite, got {self.nonfinite_cost!r}")


@dataclass(frozen=True)
class Bounds:
    """Per-dimension search box in real (not log) units; arrays are copied read-only.

    ``log_scale[d]`` True searches dimension ``d`` uniformly in log10 space (needs
    ``lower[d] > 0``). ``None`` means no log-scaled dimension.
    """

    lower: np.ndarray
    upper: np.ndarray
    log_scale: np.ndarray | None = None

    def __post_init__(self) -> None:
        lower = np.array(self.lower, dtype=float)
        upper = np.array(self.upper, dtype=float)
        if lower.ndim != 1 or lower.size == 0:
            raise ValueError(f"bounds must be non-empty 1-D arrays, got shape {lower.shape}")
        if upper.shape != lower.shape:
            raise ValueError(
                f"lower and upper must have the same shape, got {lower.shape} and {upper.shape}"
            )
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ValueError("bounds must be finite")
        bad = np.flatnonzero(~(lower < upper))
        if bad.size:
            raise ValueError(f"lower must be < upper in every dimension; fails at {bad.tolist()}")
        if self.log_scale is None:
            log_scale = np.zeros(lower.shape, dtype=bool)
        else:
            log_scale = np.array(self.log_scale, dtype=bool)
            if log_scale.shape != lower.shape:
                raise ValueError(f"log_scale must have shape {lower.shape}, got {log_scale.shape}")
        bad = np.flatnonzero(log_scale & ~(lower > 0))
        if bad.size:
            raise ValueError(f"log-scaled dimensions need lower > 0; fails at {bad.tolist()}")
        for name, arr in (("lower", lower), ("upper", upper), ("log_scale", log_scale)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def dim(self) -> int:
        """Number of search dimensions."""
        return int(self.lower.size)

    def to_search(self, x: np.ndarray) -> np.ndarray:
        """Real units -> search space (log10 on log-scaled dimensions)."""
        x = np.asarray(x, dtype=float)
        return np.where(self.log_scale, np.log10(np.where(self.log_scale, x, 1.0)), x)

    def from_search(self, u: np.ndarray) -> np.ndarray:
        """Search space -> real units, clipped to the box (absorbs log10 round-off)."""
        u = np.asarray(u, dtype=float)
        x = np.where(self.log_scale, 10.0 ** np.where(self.log_scale, u, 0.0), u)
        return np.clip(x, self.lower, self.upper)

    def contains(self, x: np.ndarray) -> np.ndarray:
        """True where every coordinate of ``x`` (..., dim) lies inside the box."""
        x = np.asarray(x, dtype=float)
        return np.all((x >= self.lower) & (x <= self.upper), axis=-1)


@dataclass(frozen=True)
class PsoProgress:
    """Reported to the callback after each iteration (1-based ``iteration``)."""

    iteration: int
    best_cost: float
    evaluations: int
    best_position: np.ndarray


@dataclass(frozen=True)
class PsoResult:
    """Outcome of :func:`minimise`; positions are in real units."""

    best_position: np.ndarray
    best_cost: float
    iterations_run: int
    history_best_cost: np.ndarray = field(repr=False)
    evaluations: int
    stopped_reason: StopReason


BatchCost = Callable[..., np.ndarray]


def _evaluate(cost: BatchCost, x: np.ndarray, penalty: float,
              ceiling: np.ndarray | None) -> np.ndarray:
    """Call the batch cost on (swarm, dim) positions; check shape, replace non-finite."""
    raw = cost(x.copy()) if ceiling is None else cost(x.copy(), ceiling.copy())
    values = np.asarray(raw, dtype=float)
    if values.shape != (x.shape[0],):
        raise ValueError(
            f"cost must return shape ({x.shape[0]},) for a ({x.shape[0]}, {x.shape[1]}) "
            f"swarm, got {values.shape}"
        )
    return np.where(np.isfinite(values), values, penalty)


def _seed_positions(initial: np.ndarray, bounds: Bounds, swarm_size: int) -> np.ndarray:
    """Validate ``initial`` ((dim,) or (k, dim), inside bounds) and return it as (k, dim)."""
    seeds = np.atleast_2d(np.asarray(initial, dtype=float))
    if seeds.ndim != 2 or seeds.shape[1] != bounds.dim:
        raise ValueError(
            f"initial must have shape ({bounds.dim},) or (k, {bounds.dim}), got {np.shape(initial)}"
        )
    if seeds.shape[0] > swarm_size:
        raise ValueError(f"initial has {seeds.shape[0]} rows, more than swarm_size {swarm_size}")
    if not np.all(np.isfinite(seeds)) or not np.all(bounds.contains(seeds)):
        raise ValueError("initial positions must be finite and inside the bounds")
    return seeds


def apply_boundary(
    u: np.ndarray, v: np.ndarray, lo: np.ndarray, hi: np.ndarray, mode: BoundaryMode
) -> tuple[np.ndarray, np.ndarray]:
    """Bring positions back into [lo, hi] and reverse the offending velocity components.

    ``reflect`` mirrors the overshoot back inside; ``clamp`` puts the particle on the
    bound. Both reverse the velocity: zeroing it instead ("absorbing" walls) was tried and
    freezes the swarm on a bound when the optimum lies just inside it. A single
    reflection suffices because |v| <= (hi - lo) and positions start inside.
    """
    below = u < lo
    above = u > hi
    if mode == "reflect":
        u = np.where(below, 2.0 * lo - u, np.where(above, 2.0 * hi - u, u))
    u = np.clip(u, lo, hi)  # clamp mode; in reflect mode guards against round-off only
    return u, np.where(below | above, -v, v)


def minimise(
    cost: BatchCost,
    bounds: Bounds,
    settings: PsoSettings,
    rng: np.random.Generator,
    callback: Callable[[PsoProgress], None] | None = None,
    initial: np.ndarray | None = None,
    ceilings: bool = False,
) -> PsoResult:
    """Minimise ``cost`` over ``bounds`` with PSO.

    ``cost`` takes the whole swarm, a (swarm_size, dim) array in real units, and returns
    (swarm_size,) costs; NaN/inf become ``settings.nonfinite_cost``. ``initial`` seeds the
    first particle(s) ((dim,) or (k, dim), inside the bounds), e.g. hand-tuned gains; the
    rest start uniformly at random in the (log-)search box. Deterministic for a given rng
    state.  ``ceilings`` calls ``cost(x, personal_best_costs)`` instead (module
    docstring): the result is identical, the cost function may do less work.
    """
    n, dim = settings.swarm_size, bounds.dim
    lo = bounds.to_search(bounds.lower)
    hi = bounds.to_search(bounds.upper)
    v_max = settings.velocity_clamp_fraction * (hi - lo)

    u = rng.uniform(lo, hi, size=(n, dim))
    if initial is not None:
        seeds = bounds.to_search(_seed_positions(initial, bounds, n))
        u[: seeds.shape[0]] = np.clip(seeds, lo, hi)
    v = rng.uniform(-v_max, v_max, size=(n, dim))

    pbest_u = u.copy()
    pbest_cost = np.full(n, np.inf)
    gbest_u = u[0].copy()
    gbest_cost = np.inf
    reference = np.inf
    stale = 0
    history = np.empty(settings.max_iterations)
    stopped: StopReason = "max_iterations"
    iteration = 0

    for iteration in range(1, settings.max_iterations + 1):
        costs = _evaluate(cost, bounds.from_search(u), settings.nonfinite_cost,
                          pbest_cost if ceilings else None)
        improved = costs < pbest_cost
        pbest_cost = np.where(improved, costs, pbest_cost)
        pbest_u[improved] = u[improved]
        g = int(np.argmin(pbest_cost))
        if pbest_cost[g] < gbest_cost:
            gbest_cost = float(pbest_cost[g])
            gbest_u = pbest_u[g].copy()
        history[iteration - 1] = gbest_cost

        if callback is not None:
            callback(
                PsoProgress(
                    iteration=iteration,
                    best_cost=gbest_cost,
                    evaluations=iteration * n,
                    best_position=bounds.from_search(gbest_u),
                )
            )

        if settings.patience is not None:
            threshold = reference - settings.min_improvement * abs(reference)
            if not np.isfinite(reference) or gbest_cost < threshold:
                reference = gbest_cost
                stale = 0
            else:
                stale += 1
                if stale >= settings.patience:
                    stopped = "patience"
                    break
        if iteration == settings.max_iterations:
            break

        w = settings.w_max - iteration * (settings.w_max - settings.w_min) / (
            settings.max_iterations
        )
        r1 = rng.random((n, dim))
        r2 = rng.random((n, dim))
        v = w * v + settings.c1 * r1 * (pbest_u - u) + settings.c2 * r2 * (gbest_u - u)
        v = np.clip(v, -v_max, v_max)
        u, v = apply_boundary(u + v, v, lo, hi, settings.boundary)

    return PsoResult(
        best_position=bounds.from_search(gbest_u),
        best_cost=gbest_cost,
        iterations_run=iteration,
        history_best_cost=history[:iteration].copy(),
        evaluations=iteration * n,
        stopped_reason=stopped,
    )
