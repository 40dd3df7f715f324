"""Two-stage PSO tuning of one controller (docs/design.md section 4).

Stage ``inner`` searches the altitude and attitude gains (4 channels times the
controller's terms per channel), then stage ``outer`` searches x and y with the stage-1
gains fixed.  The starting gains (by default the hand gains of
``autopilot/gains/hand.yaml``) are seeded as one particle, so a stage never ends worse
than it started.  The search box and its widening are ``tuning.bounds``; a stage's cost
is ``tuning.objective``: the paper's step-test ITAE on the tuning plant, the robustness
plant's tests (``robust_plants``, default ("full",) in the CLI: the stage's test and the
``combined`` test flown on the full plant, whose actuator lag, mixer and rotor
saturation the paper plant lacks) and, with the ``robust`` objective (the default), the
disturbance cases of ``tuning.disturbances`` in both stages.

``--bound CH.TERM=LO:HI`` replaces one entry.  The ``tuning:`` header written with the
gains records controller, plant, objective (with its disturbance cases and weights),
per-stage costs before/after, iterations, stop reason, seed, settings, date and
throughput, every widening and every gain left on a bound.
"""

from __future__ import annotations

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
from autopilot.tuning.bounds import (
    MAX_WIDENINGS,
    BoundHit,
    check_overrides,
    final_hits,
    stage_bounds,
    stage_gain_names,
    stage_limits,
    widening_search,
)
from autopilot.tuning.disturbances import OBJECTIVES, disturbances_for
from autopilot.tuning.executor import compile_kernels, make_batch_cost, swarm_client
from autopilot.tuning.header_values import sig6
from autopilot.tuning.objective import stage_cost_fn
from autopilot.tuning.pso import PsoProgress, PsoSettings
from autopilot.tuning.step_tests import STAGES, StepSettings, stage_indices
from sim.params import SimParams
from sim.sensor_params import SensorParams

if TYPE_CHECKING:
    from distributed import Client

def hand_gains(controller: str) -> Gains:
    """The hand-placed gains shipped in ``autopilot/gains/hand.yaml`` (the PSO's seed)."""
    ref = resources.files("autopilot") / "gains" / "hand.yaml"
    with resources.as_file(ref) as path:
        return load_gains_file(path)[controller]


@dataclass(frozen=True)
class TuneSettings:
    """What to tune and how; PSO defaults are Table 1 (swarm 30, 1000 iterations).

    ``robust_plants`` adds the robustness term (module docstring); () is the paper's
    pure configuration.  ``objective`` "robust" (default) adds the disturbance cases of
    ``tuning.disturbances`` to both stages; "paper" scores the step tests only.
    ``ceilings`` stops flying a particle's experiments once its ITAE exceeds its
    personal best (``pso.minimise``): the same result, less work.
    ``sensors``: fly every experiment on estimates from these sensors (named
    ``sensing`` in the header; their noise drawn from ``seed``); None: the true state.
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
    objective: str = "robust"
    sensors: SensorParams | None = None
    sensing: str = "ideal"

    def __post_init__(self) -> None:
        registry.spec(self.controller)  # ValueError naming the choices
        if self.objective not in OBJECTIVES:
            raise ValueError(f"unknown objective '{self.objective}' "
                             f"({' or '.join(OBJECTIVES)})")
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
        return {"cost_before": sig6(self.cost_before), "cost_after": sig6(self.cost_after),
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
        warm = functools.partial(_evaluate_start, tuple(
            (_cost_fn(stage, settings, params, current, threads),
             current.as_array()[stage_indices(settings.controller, stage)])
            for stage in order))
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


def _evaluate_start(stages: tuple[tuple[Callable[..., Any], np.ndarray], ...]) -> None:
    """The warm-up: one particle (the starting gains) through each stage's cost, with a
    ceiling, as the PSO calls it, so every kernel they run is compiled (or loaded)."""
    for cost_fn, start in stages:
        cost_fn(start[None, :], np.array([np.inf]))


def _cost_fn(stage: str, settings: TuneSettings, params: SimParams, current: Gains,
             threads: int | None) -> functools.partial:
    """The stage's batch cost (``objective.stage_cost_fn``) for these settings."""
    return stage_cost_fn(stage, settings.controller, current, settings.plant, params,
                         settings.steps, settings.control, threads, settings.robust_plants,
                         count_periods=True, objective=settings.objective,
                         sensors=settings.sensors, sensing=settings.sensing,
                         sensor_seed=settings.seed)


def _tune_stage(stage: str, settings: TuneSettings, params: SimParams, current: Gains,
                client: Client | None, threads: int | None, progress: ProgressFn | None
                ) -> tuple[StageResult, Gains]:
    """One stage: PSO in the stage's box, widened where its best sits on a bound
    (``bounds.widening_search``: one PSO run per round, seeded with the best and the
    starting gains; the same rng throughout)."""
    ctrl = settings.controller
    cost_fn = _cost_fn(stage, settings, params, current, threads)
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
    final = final_hits(kept, bounds, names, user, limits, widened,
                       settings.max_widenings) if improved else []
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
        "objective": settings.objective,
        "sensors": settings.sensing,
        "disturbances": {st: [c.header() for c in disturbances_for(settings.objective, st)]
                         for st in settings.stages},
        "ceilings": bool(settings.ceilings),
        "date": date or _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "seed": int(settings.seed),
        "workers": int(settings.workers),
        "stages": {r.stage: r.header() for r in results},
        "particle_steps_per_s": round(flown_rate(results)),
        "pso": {k: (v if not isinstance(v, float) else sig6(v)) for k, v in pso.items()},
        "steps": {k: sig6(v) for k, v in asdict(settings.steps).items()},
        "control": {k: v for k, v in asdict(settings.control).items() if k != "outer_loop"},
        "control_dt_s": sig6(params.control_dt_s),
        "bounds_overrides": {k: [sig6(a), sig6(b)] for k, (a, b) in settings.bounds.items()},
        "max_widenings": int(settings.max_widenings),
        "at_bound": [h.header() for r in results for h in r.at_bound],
    }
