"""Tuning over several PSO seeds: run each, measure how far apart they land, keep the best.

A PSO run is random: two seeds can end in different basins.  ``tune_seeds`` runs
``tune`` once per seed (the same settings otherwise, so each run is exactly the run
``autopilot tune --seed S`` makes) and ranks them by their total final cost, the sum of
the stages' ``cost_after`` (the weighted eq. 40 ITAE each stage minimised).
Before a seed is kept its gains fly the acceptance manoeuvres (``acceptance``): the
ITAE of the step tests accepts an overshoot of most of a metre, the project's shipped
gains do not.  Nor is a seed kept with a gain left on a search bound that is not a
physical limit.  The kept seed is the lowest-cost one that passes; the others' reasons
are recorded (``rejected``).  ``seed_spread`` summarises a set of tuned gains from
their ``tuning:`` headers (and the rejections), so the same report can be made from
gains files tuned separately (on other machines): per-stage final cost and each
searched gain's min, median and max over the seeds, and the ratio max/min of each gain
(1.0 = every seed found the same value).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import nullcontext
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from autopilot.control.gains import Gains
from autopilot.tuning.acceptance import acceptance_failures
from autopilot.tuning.bounds import stage_gain_names
from autopilot.tuning.executor import swarm_client
from autopilot.tuning.header_values import sig6
from autopilot.tuning.tune import ProgressFn, TuneResult, TuneSettings, tune
from sim.params import SimParams

if TYPE_CHECKING:
    from distributed import Client


def parse_seeds(text: str) -> tuple[int, ...]:
    """'0-4' -> (0, 1, 2, 3, 4); '1,5,9' -> (1, 5, 9); ValueError if malformed,
    negative or repeated."""
    seeds: list[int] = []
    for part in text.split(","):
        a, dash, b = part.strip().partition("-")
        try:
            lo = int(a)
            hi = int(b) if dash else lo
        except ValueError:
            raise ValueError(f"seeds '{text}': expected a list like 0-4 or 1,5,9") from None
        if lo < 0 or hi < lo:
            raise ValueError(f"seeds '{text}': '{part.strip()}' is not a range of seeds >= 0")
        seeds.extend(range(lo, hi + 1))
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds '{text}': a seed is repeated")
    return tuple(seeds)


def total_cost(header: Mapping[str, Any]) -> float:
    """Sum of the stages' final costs in a ``tuning:`` header (inf if none)."""
    stages = header.get("stages") or {}
    if not stages:
        return float("inf")
    return float(sum(float(s["cost_after"]) for s in stages.values()))


def seed_spread(tuned: Sequence[Gains],
                rejected: Mapping[int, Sequence[str]] | None = None) -> dict[str, Any]:
    """The spread of tuned gains over seeds, from their ``tuning:`` headers.

    ``rejected`` maps a seed to why its gains failed the acceptance manoeuvres; a seed
    whose header lists a gain on a search bound that is not a physical limit is rejected
    too (the bound, not the ITAE, chose it).  Returns
    {seeds, best_seed (lowest ``total_cost`` among the seeds not rejected, or among all
    if every one was; the first on a tie), none_accepted, rejected {seed: [why, ...]},
    total_cost {seed: cost}, cost_after {stage: {seed: cost}}, cost_spread {stage: {min,
    median, max}}, gains {ch.term: {min, median, max, max_over_min, best}}, at_bound
    {seed: [gain, ...]}}.  ValueError if the gains disagree on controller or a seed
    repeats.
    """
    if not tuned:
        raise ValueError("no tuned gains to compare")
    ctrl = tuned[0].controller
    if any(g.controller != ctrl for g in tuned):
        raise ValueError("tuned gains of different controllers cannot be compared")
    seeds = [int(g.tuning["seed"]) for g in tuned]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seed repeated among the tuned gains: {seeds}")
    totals = [total_cost(g.tuning) for g in tuned]
    rejected = {int(k): list(v) for k, v in (rejected or {}).items() if v}
    for sd, g in zip(seeds, tuned, strict=True):  # a gain the box chose disqualifies too
        hits = [f"{h['gain']} on its {h['side']} search bound ({h['fixed']})"
                for h in g.tuning.get("at_bound", []) if h.get("fixed") != "physical"]
        if hits:
            rejected[sd] = rejected.get(sd, []) + hits
    accepted = [i for i, sd in enumerate(seeds) if sd not in rejected]
    pool = accepted or list(range(len(seeds)))
    best = min(pool, key=lambda i: totals[i])
    stages = list(tuned[0].tuning.get("stages") or {})
    cost_after = {st: {s: float(g.tuning["stages"][st]["cost_after"])
                       for s, g in zip(seeds, tuned, strict=True)} for st in stages}
    names = [n for st in stages for n in stage_gain_names(ctrl, st)]
    gains = {}
    for name in names:
        ch, _, term = name.partition(".")
        v = np.array([g.get(ch, term) for g in tuned])
        gains[name] = {"min": sig6(v.min()), "median": sig6(np.median(v)),
                       "max": sig6(v.max()), "max_over_min": sig6(v.max() / v.min()),
                       "best": sig6(v[best])}
    return {
        "seeds": seeds,
        "best_seed": seeds[best],
        "none_accepted": not accepted,
        "rejected": rejected,
        "total_cost": {s: sig6(c) for s, c in zip(seeds, totals, strict=True)},
        "cost_after": {st: {s: sig6(c) for s, c in per.items()}
                       for st, per in cost_after.items()},
        "cost_spread": {st: _stats(list(per.values())) for st, per in cost_after.items()},
        "gains": gains,
        "at_bound": {s: [h["gain"] for h in g.tuning.get("at_bound", [])]
                     for s, g in zip(seeds, tuned, strict=True)},
    }


def best_of(tuned: Sequence[Gains],
            rejected: Mapping[int, Sequence[str]] | None = None) -> Gains:
    """The kept gains (``seed_spread``'s best seed), their header extended with
    ``seed_study``."""
    spread = seed_spread(tuned, rejected)
    best = next(g for g in tuned if int(g.tuning["seed"]) == spread["best_seed"])
    return Gains(best.controller, best.values, {**best.tuning, "seed_study": spread})


@dataclass(frozen=True)
class SeedStudy:
    """Every seed's ``TuneResult`` in run order and the best gains (``best_of``)."""

    results: tuple[TuneResult, ...]
    best: Gains

    @property
    def spread(self) -> dict[str, Any]:
        """``seed_spread`` of the runs (the best gains' ``seed_study`` header)."""
        return self.best.tuning["seed_study"]

    @property
    def best_result(self) -> TuneResult:
        """The run whose gains were kept."""
        seed = self.spread["best_seed"]
        return next(r for r in self.results if r.gains.tuning["seed"] == seed)


def tune_seeds(settings: TuneSettings, seeds: Iterable[int], params: SimParams | None = None,
               initial: Gains | None = None, progress: ProgressFn | None = None,
               client: Client | None = None,
               on_seed: Callable[[int, TuneResult], None] | None = None,
               accept: Callable[[Gains], list[str]] | None = acceptance_failures
               ) -> SeedStudy:
    """``tune`` once per seed (``settings`` with that seed), one after the other; the
    swarm of each is evaluated as ``settings`` says (here or on Dask: one cluster, or
    ``client``, serves every seed).  ``progress`` is called as ``tune`` calls it, with
    the stage named "seed S STAGE"; ``on_seed(seed, result)`` as each run ends.  Each
    seed's gains then fly ``accept`` (default the acceptance manoeuvres; None skips
    them), which returns why they fail."""
    results = []
    with swarm_client(settings.workers, settings.scheduler) if client is None \
            else nullcontext(client) as engine:  # one cluster for every seed
        for seed in seeds:
            res = tune(dataclasses.replace(settings, seed=int(seed)), params, initial,
                       _labelled(progress, int(seed)), client=engine)
            results.append(res)
            if on_seed is not None:
                on_seed(int(seed), res)
    if not results:
        raise ValueError("no seeds to tune with")
    rejected = {} if accept is None else {
        int(r.gains.tuning["seed"]): accept(r.gains) for r in results}
    return SeedStudy(tuple(results), best_of([r.gains for r in results], rejected))


def _labelled(progress: ProgressFn | None, seed: int) -> ProgressFn | None:
    """``progress`` with the stage name prefixed by "seed S "."""
    if progress is None:
        return None
    return lambda stage, p, rate: progress(f"seed {seed} {stage}", p, rate)


def _stats(values: list[float]) -> dict[str, float]:
    v = np.array(values, dtype=float)
    return {"min": sig6(v.min()), "median": sig6(np.median(v)), "max": sig6(v.max())}

