"""Two-stage PSO tuning of one controller against the step-test ITAE (docs/design.md section 4).

Stage ``inner`` searches the altitude and attitude gains (4 channels times the
controller's terms per channel), then stage ``outer`` searches x and y with the stage-1
gains fixed.  The
starting gains (by default the hand gains of ``autopilot/gains/hand.yaml``) are seeded as
one particle, so a stage never ends worse than it started.  Every gain is searched in
log10 space, starting inside absolute bounds per controller, channel group and term,
declared by each controller's module (``ControllerSpec.search_bounds``, through
``control.registry``): a factor of 2 either side of the hand gains
(``autopilot/gains/hand.yaml``, pole placement).  The box must not choose the answer:
when a stage's best gain ends within ``AT_BOUND_FRACTION`` of a bound, that bound moves
out by ``WIDEN_FACTOR`` and the stage continues (``widening_search``), up to
``max_widenings`` times, never past a limit the controller declares
(``ControllerSpec.limits``) and never for a ``--bound`` the user gave.  Gains still on a
bound at the end are reported (``BoundHit``: in the table, ``--json`` and the
``tuning:`` header).  A decade-wide fixed box, tried first, found gains that crashed the
full plant outside the tests and drove the integral terms to their floors; the
robustness term below flies that manoeuvre, so widened gains must pass it.

Robustness term (``robust_plants``, default ("full",) in the CLI): each particle also
flies the stage's step test on the full plant, and the ``combined`` step test there (x, y,
altitude and yaw steps at once, outer loop on, ITAE over all six channels).  Both ITAEs
are added to the stage's cost.
Gains tuned on the paper plant alone have no actuator lag, no mixer and no rotor
saturation to respect.

``--bound CH.TERM=LO:HI`` replaces one entry.  The ``tuning:`` header written with the
gains records controller, plant, per-stage costs before/after, iterations, stop reason,
seed, settings, date and throughput.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import functools
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from importlib import resources
from typing import TYPE_CHECKING, Any

import numpy as np

from autopilot.control import registry
from autopilot.control.gains import ControlSettings, Gains, load_gains_file
from autopilot.control.layout import CHANNELS
from autopilot.tuning.executor import compile_kernels, make_batch_cost, swarm_client
from autopilot.tuning.pso import Bounds, PsoProgress, PsoResult, PsoSettings, minimise
from autopilot.tuning.step_tests import (
    STAGE_CHANNELS,
    STAGES,
    StepSettings,
    stage_cost_fn,
    stage_indices,
)
from sim.params import SimParams

if TYPE_CHECKING:
    from distributed import Client

# A tuned gain within this fraction of a search bound is "on the bound".
AT_BOUND_FRACTION = 0.01
# A bound the best hits moves outward by this factor and the stage continues, at most
# ``TuneSettings.max_widenings`` times per stage (4 rounds: up to 2 * 4**4 = 512x the
# hand gain either way from the factor-2 box).
WIDEN_FACTOR = 4.0
MAX_WIDENINGS = 4


def hand_gains(controller: str) -> Gains:
    """The hand-placed gains shipped in ``autopilot/gains/hand.yaml`` (the PSO's seed)."""
    ref = resources.files("autopilot") / "gains" / "hand.yaml"
    with resources.as_file(ref) as path:
        return load_gains_file(path)[controller]


def default_bounds(controller: str, channel: str, term: str) -> tuple[float, float]:
    """The documented search range of one gain (its controller's ``search_bounds``)."""
    return registry.spec(controller).bounds(channel, term)


def stage_bounds(controller: str, stage: str,
                 overrides: Mapping[str, tuple[float, float]] | None = None) -> Bounds:
    """Log-scaled ``Bounds`` of a stage's searched gains (``stage_indices`` order).

    ``overrides`` maps "channel.term" to (lower, upper); ValueError if one is unknown,
    not positive or not increasing.
    """
    overrides = dict(overrides or {})
    check_overrides(controller, overrides)
    lo, hi = [], []
    for ch in STAGE_CHANNELS[stage]:
        for t in registry.spec(controller).terms:
            a, b = overrides.get(f"{ch}.{t}", default_bounds(controller, ch, t))
            lo.append(a)
            hi.append(b)
    n = len(lo)
    return Bounds(np.array(lo), np.array(hi), np.ones(n, dtype=bool))


def check_overrides(controller: str, overrides: Mapping[str, tuple[float, float]]) -> None:
    """ValueError naming the first bad "channel.term" = (lower, upper) entry."""
    terms = registry.spec(controller).terms
    for key, (a, b) in overrides.items():
        ch, _, t = key.partition(".")
        if ch not in CHANNELS or t not in terms:
            raise ValueError(f"unknown gain '{key}' for {controller} (channel.term with "
                             f"channel in {', '.join(CHANNELS)} and term in "
                             f"{', '.join(terms)})")
        if not (np.isfinite(a) and np.isfinite(b) and a > 0):
            raise ValueError(f"bounds of {key} must be finite and > 0 (log-scaled search)")
        if not a < b:
            raise ValueError(f"bounds of {key} are inverted or empty: {a} >= {b}")


@dataclass(frozen=True)
class TuneSettings:
    """What to tune and how; PSO defaults are Table 1 (swarm 30, 1000 iterations).

    ``robust_plants`` adds the robustness term (module docstring); () is the paper's
    pure configuration.  ``ceilings`` stops flying a particle's step tests once its
    ITAE exceeds its personal best (``pso.minimise``): the same result, less work.
    ``workers`` 1 and no ``scheduler`` evaluate the swarm in this process (numba
    threads); ``workers`` > 1 on an embedded Dask LocalCluster of that many one-thread
    processes; ``scheduler`` ("tcp://HOST:PORT") on an existing Dask cluster (waiting
    for ``workers`` workers).  All give the same result (``executor``).
    """

    controller: str
    plant: str = "paper"
    stages: tuple[str, ...] = STAGES
    pso: PsoSettings = field(default_factory=PsoSettings)
    seed: int = 0
    workers: int = 1
    steps: StepSettings = field(default_factory=StepSettings)
    control: ControlSettings = field(default_factory=ControlSettings)
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    robust_plants: tuple[str, ...] = ("full",)
    ceilings: bool = True
    scheduler: str | None = None
    max_widenings: int = MAX_WIDENINGS

    def __post_init__(self) -> None:
        registry.spec(self.controller)  # ValueError naming the choices
        if self.plant not in ("paper", "full"):
            raise ValueError(f"unknown plant '{self.plant}' (paper or full)")
        if not self.stages or any(s not in STAGES for s in self.stages):
            raise ValueError(f"stages must be a non-empty subset of {STAGES}, "
                             f"got {self.stages!r}")
        bad = [p for p in self.robust_plants if p not in ("paper", "full")]
        if bad:
            raise ValueError(f"unknown robustness plant '{bad[0]}' (paper or full)")
        if int(self.workers) != self.workers or self.workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {self.workers!r}")
        check_overrides(self.controller, self.bounds)
        if int(self.max_widenings) != self.max_widenings or self.max_widenings < 0:
            raise ValueError(f"max_widenings must be an integer >= 0, got "
                             f"{self.max_widenings!r}")


@dataclass(frozen=True)
class BoundHit:
    """A tuned gain that ended within ``AT_BOUND_FRACTION`` of its search bound.

    ``fixed`` says why the bound was not widened: "user" (a ``--bound`` override),
    "physical" (a limit the controller declares, ``ControllerSpec.limits``) or
    "widenings" (``max_widenings`` used up).
    """

    gain: str
    side: str
    bound: float
    value: float
    fixed: str

    def header(self) -> dict[str, Any]:
        return {"gain": self.gain, "side": self.side, "bound": _num(self.bound),
                "value": _num(self.value), "fixed": self.fixed}

    def text(self) -> str:
        why = {"user": "a --bound override", "physical": "a physical limit",
               "widenings": "no widenings left"}[self.fixed]
        return (f"{self.gain} = {self.value:.6g} is on its {self.side} search bound "
                f"{self.bound:.6g} ({why})")


@dataclass(frozen=True)
class StageResult:
    """One stage's outcome; costs are the weighted eq. 40 sums of that stage."""

    stage: str
    cost_before: float
    cost_after: float
    iterations: int
    evaluations: int
    stop_reason: str
    wall_s: float
    periods_per_evaluation: int
    periods_flown: int
    history: np.ndarray = field(repr=False)
    widened: tuple[dict[str, Any], ...] = ()
    at_bound: tuple[BoundHit, ...] = ()
    search_range: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def particle_steps_per_s(self) -> float:
        """Control periods actually flown per wall second (the kernels' throughput)."""
        return self.periods_flown / self.wall_s if self.wall_s > 0 else 0.0

    @property
    def effective_particle_steps_per_s(self) -> float:
        """Periods a PSO without ceilings would have flown, per wall second."""
        nominal = self.evaluations * self.periods_per_evaluation
        return nominal / self.wall_s if self.wall_s > 0 else 0.0

    @property
    def pruned_fraction(self) -> float:
        """Share of the nominal periods that the ceilings saved (0 without them)."""
        nominal = self.evaluations * self.periods_per_evaluation
        return 1.0 - self.periods_flown / nominal if nominal else 0.0

    def header(self) -> dict[str, Any]:
        """Plain-typed summary for the gains file and --json."""
        return {"cost_before": _num(self.cost_before), "cost_after": _num(self.cost_after),
                "iterations": self.iterations, "evaluations": self.evaluations,
                "stop_reason": self.stop_reason, "wall_s": round(self.wall_s, 2),
                "particle_steps_per_s": round(self.particle_steps_per_s),
                "effective_particle_steps_per_s": round(self.effective_particle_steps_per_s),
                "pruned_fraction": round(self.pruned_fraction, 4),
                "widened": [dict(w) for w in self.widened],
                "at_bound": [h.header() for h in self.at_bound]}


@dataclass(frozen=True)
class TuneResult:
    """Tuned gains (with their ``tuning`` header), each stage's result, and the seconds
    the kernels took to compile (or load) per worker ("local" in this process), which
    are not in the stages' ``wall_s``."""

    gains: Gains
    stages: tuple[StageResult, ...]
    compile_s: dict[str, float] = field(default_factory=dict)

    @property
    def particle_steps_per_s(self) -> float:
        """Closed-loop control periods flown per wall second over all stages."""
        return flown_rate(self.stages)

    @property
    def at_bound(self) -> tuple[BoundHit, ...]:
        """Every tuned gain that ended on a search bound, all stages."""
        return tuple(h for s in self.stages for h in s.at_bound)

    @property
    def effective_particle_steps_per_s(self) -> float:
        """Periods a PSO without ceilings would have flown, per wall second, all stages."""
        wall = sum(s.wall_s for s in self.stages)
        nominal = sum(s.evaluations * s.periods_per_evaluation for s in self.stages)
        return nominal / wall if wall > 0 else 0.0


def flown_rate(stages: Iterable[StageResult]) -> float:
    """Control periods flown per wall second over ``stages`` (0 for no time)."""
    stages = tuple(stages)
    wall = sum(s.wall_s for s in stages)
    return sum(s.periods_flown for s in stages) / wall if wall > 0 else 0.0


ProgressFn = Callable[[str, PsoProgress, float], None]


def _num(v: float) -> float:
    return float(f"{float(v):.6g}")


def tune(settings: TuneSettings, params: SimParams | None = None,
         initial: Gains | None = None, progress: ProgressFn | None = None,
         date: str | None = None, client: Client | None = None) -> TuneResult:
    """Run the requested stages in order (inner before outer); returns tuned gains.

    ``initial`` defaults to the hand gains (``hand_gains``), so re-running the shipped
    configuration reproduces the shipped gains bit for bit (the kernels allow no fused
    multiply-add or reassociation, docs/design.md section 3); ``progress(stage,
    pso_progress, particle_steps_per_s)`` is called after each iteration.  The PSO of
    stage k draws from ``numpy.random.default_rng([seed, k])``, so a seed fixes the
    whole run for one build of the kernels, wherever the swarm is evaluated: here, or
    on the Dask ``client`` if given (else the one ``settings`` asks for, opened and
    closed here; ``engine.cluster.ClusterError`` if it cannot be started or reached),
    after a warm-up that compiles the kernels once per worker (``TuneResult.compile_s``).
    """
    params = params or SimParams()
    current = initial or hand_gains(settings.controller)
    if current.controller != settings.controller:
        raise ValueError(f"initial gains are {current.controller}, not {settings.controller}")
    order = [s for s in STAGES if s in settings.stages]
    results: list[StageResult] = []
    with _client(settings, client) as engine:
        threads = None if engine is None else 1  # a worker is one thread
        warm = functools.partial(_evaluate_start, stage_cost_fn(
            order[0], settings.controller, current, settings.plant, params, settings.steps,
            settings.control, threads, settings.robust_plants, count_periods=True),
            current.as_array()[stage_indices(settings.controller, order[0])])
        compile_s = compile_kernels(engine, warm)
        for stage in order:
            res, current = _tune_stage(stage, settings, params, current, engine, threads,
                                       progress)
            results.append(res)
    header = tuning_header(settings, params, results, date)
    gains = Gains(current.controller, current.values, header)
    return TuneResult(gains, tuple(results), compile_s)


@contextmanager
def _client(settings: TuneSettings, client: Client | None) -> Iterator[Client | None]:
    """``client`` if given, else ``executor.swarm_client`` for the settings."""
    if client is not None:
        yield client
        return
    with swarm_client(settings.workers, settings.scheduler) as own:
        yield own


def _evaluate_start(cost_fn: Callable[..., Any], start: np.ndarray) -> None:
    """The warm-up: one particle (the starting gains) through a stage's cost, with a
    ceiling, as the PSO calls it, so every kernel it runs is compiled (or loaded)."""
    cost_fn(start[None, :], np.array([np.inf]))


def _tune_stage(stage: str, settings: TuneSettings, params: SimParams, current: Gains,
                client: Client | None, threads: int | None, progress: ProgressFn | None
                ) -> tuple[StageResult, Gains]:
    """One stage: PSO in the stage's box; while the best has a gain within
    ``AT_BOUND_FRACTION`` of a bound that may move, widen that bound by ``WIDEN_FACTOR``
    (not past a declared limit) and continue from the best found (one PSO run per
    round, seeded with the best and the starting gains; the same rng throughout)."""
    ctrl = settings.controller
    cost_fn = stage_cost_fn(stage, ctrl, current, settings.plant, params, settings.steps,
                            settings.control, threads, settings.robust_plants,
                            count_periods=True)
    periods = sum(e.periods for e in cost_fn.keywords["exps"])
    index = stage_indices(ctrl, stage)
    names = stage_gain_names(ctrl, stage)
    bounds = stage_bounds(ctrl, stage, settings.bounds)
    limits = stage_limits(ctrl, stage)
    user = np.array([n in settings.bounds for n in names])
    start = current.as_array()[index]
    seeds = np.clip(start, bounds.lower, bounds.upper)[None, :]
    rng = np.random.default_rng([settings.seed, STAGES.index(stage)])
    with make_batch_cost(cost_fn, client) as batch:
        cost_before = float(batch.evaluate(start[None, :])[0][0])
        t0 = time.perf_counter()

        def report(p: PsoProgress) -> None:
            if progress is not None:
                el = time.perf_counter() - t0
                progress(stage, p, batch.periods_flown / el if el > 0 else 0.0)

        search = widening_search(batch, bounds, names, user, limits, settings.pso, rng,
                                 seeds, settings.ceilings, settings.max_widenings, report)
        wall = time.perf_counter() - t0
    out, bounds = search.result, search.bounds
    iterations, evaluations = search.iterations, search.evaluations
    widened = search.widened
    improved = out.best_cost < cost_before
    kept = out.best_position  # used only if it improved on the start
    final = []
    for d, side in bound_hits(kept, bounds) if improved else ():
        fixed = "user" if user[d] else "physical" if _at_limit(bounds, limits, d, side) \
            else "widenings"
        b = bounds.lower[d] if side == "lower" else bounds.upper[d]
        final.append(BoundHit(names[d], side, float(b), float(kept[d]), fixed))
    best_gains = current
    after = cost_before
    if improved:
        vec = current.as_array()
        vec[index] = out.best_position
        best_gains = Gains.from_vector(ctrl, vec)
        after = float(out.best_cost)
    res = StageResult(stage, cost_before, after, iterations, evaluations,
                      out.stopped_reason, wall, periods, batch.periods_flown,
                      search.history, tuple(widened), tuple(final),
                      {n: (float(bounds.lower[d]), float(bounds.upper[d]))
                       for d, n in enumerate(names)})
    return res, best_gains


@dataclass(frozen=True)
class WideningSearch:
    """``widening_search``'s outcome: the last PSO run, the final box, totals over the
    rounds, each widening ({gain, side, from, to, after_iteration}) and the best-cost
    history of all rounds end to end."""

    result: PsoResult
    bounds: Bounds
    iterations: int
    evaluations: int
    widened: tuple[dict[str, Any], ...]
    history: np.ndarray


def widening_search(cost: Callable[..., Any], bounds: Bounds, names: list[str],
                    fixed: np.ndarray, limits: tuple[np.ndarray, np.ndarray],
                    pso: PsoSettings, rng: np.random.Generator, seeds: np.ndarray,
                    ceilings: bool, max_widenings: int,
                    report: Callable[[PsoProgress], None] | None = None) -> WideningSearch:
    """PSO over ``bounds``; while the best has a coordinate within ``AT_BOUND_FRACTION``
    of a bound that may move (not ``fixed``, not on its ``limits``), widen that bound by
    ``WIDEN_FACTOR`` (clipped to the limit) and run again from the best found (seeded
    with it and ``seeds``), at most ``max_widenings`` times.  ``report`` gets progress
    with the iteration counted over all rounds."""
    widened: list[dict[str, Any]] = []
    histories = []
    iterations = evaluations = 0
    start = seeds
    for round_ in range(max_widenings + 1):
        done = iterations

        def on_progress(p: PsoProgress, done: int = done) -> None:
            if report is not None:
                report(dataclasses.replace(p, iteration=done + p.iteration))

        out = minimise(cost, bounds, pso, rng, on_progress, seeds, ceilings)
        iterations += out.iterations_run
        evaluations += out.evaluations
        histories.append(out.history_best_cost)
        best = out.best_position
        movable = [(d, side) for d, side in bound_hits(best, bounds)
                   if not fixed[d] and not _at_limit(bounds, limits, d, side)]
        if not movable or round_ == max_widenings:
            break
        lower, upper = bounds.lower.copy(), bounds.upper.copy()
        for d, side in movable:
            if side == "lower":
                old, lower[d] = lower[d], max(lower[d] / WIDEN_FACTOR, limits[0][d])
                new = lower[d]
            else:
                old, upper[d] = upper[d], min(upper[d] * WIDEN_FACTOR, limits[1][d])
                new = upper[d]
            widened.append({"gain": names[d], "side": side, "from": _num(old),
                            "to": _num(new), "after_iteration": iterations})
        bounds = Bounds(lower, upper, bounds.log_scale)
        seeds = np.vstack((best, np.clip(start, lower, upper)))
    return WideningSearch(out, bounds, iterations, evaluations, tuple(widened),
                          np.concatenate(histories))


def stage_gain_names(controller: str, stage: str) -> list[str]:
    """"channel.term" of each searched gain of a stage, in ``stage_indices`` order."""
    terms = registry.spec(controller).terms
    return [f"{ch}.{t}" for ch in STAGE_CHANNELS[stage] for t in terms]


def stage_limits(controller: str, stage: str) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) limits the widening never crosses, per searched gain: the
    controller's declared physical or stability limits, else (0, inf)."""
    spec = registry.spec(controller)
    lo, hi = [], []
    for name in stage_gain_names(controller, stage):
        ch, _, t = name.partition(".")
        a, b = spec.limit(ch, t)
        lo.append(a)
        hi.append(b)
    return np.array(lo), np.array(hi)


def bound_hits(x: np.ndarray, bounds: Bounds) -> list[tuple[int, str]]:
    """(dimension, "lower"/"upper") of each coordinate within ``AT_BOUND_FRACTION`` of a
    bound (relative to the bound)."""
    out = []
    for d, v in enumerate(x):
        if v <= bounds.lower[d] * (1.0 + AT_BOUND_FRACTION):
            out.append((d, "lower"))
        elif v >= bounds.upper[d] / (1.0 + AT_BOUND_FRACTION):
            out.append((d, "upper"))
    return out


def _at_limit(bounds: Bounds, limits: tuple[np.ndarray, np.ndarray], d: int,
              side: str) -> bool:
    """True if bound ``side`` of dimension ``d`` already sits on its declared limit."""
    if side == "lower":
        return bool(bounds.lower[d] <= limits[0][d])
    return bool(bounds.upper[d] >= limits[1][d])


def tuning_header(settings: TuneSettings, params: SimParams, results: list[StageResult],
                  date: str | None = None) -> dict[str, Any]:
    """The ``tuning:`` header of a tuned gains section (plain YAML types only)."""
    pso = asdict(settings.pso)
    pso.pop("nonfinite_cost", None)
    return {
        "method": "pso",
        "controller": settings.controller,
        "plant": settings.plant,
        "robust_plants": list(settings.robust_plants),
        "ceilings": bool(settings.ceilings),
        "date": date or _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "seed": int(settings.seed),
        "workers": int(settings.workers),
        "stages": {r.stage: r.header() for r in results},
        "particle_steps_per_s": round(flown_rate(results)),
        "pso": {k: (v if not isinstance(v, float) else _num(v)) for k, v in pso.items()},
        "steps": {k: _num(v) for k, v in asdict(settings.steps).items()},
        "control": {k: v for k, v in asdict(settings.control).items() if k != "outer_loop"},
        "control_dt_s": _num(params.control_dt_s),
        "bounds_overrides": {k: [_num(a), _num(b)] for k, (a, b) in settings.bounds.items()},
        "max_widenings": int(settings.max_widenings),
        "at_bound": [h.header() for r in results for h in r.at_bound],
    }
