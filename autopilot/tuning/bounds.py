"""Search boxes that do not choose the answer: the ranges, their widening, and the
rule that says a gain sits on a bound.

Every gain is searched in log10 space, starting inside absolute bounds per controller,
channel group and term, declared by each controller's module
(``ControllerSpec.search_bounds``): a factor of 2 either side of the hand gains.  When a
PSO round ends with its best gain on a bound (below), that bound moves out by
``WIDEN_FACTOR`` and the stage continues from the best found (``widening_search``), at
most ``max_widenings`` times per bound side, never past a limit the controller declares
(``ControllerSpec.limits``, each with its reason) and never for a ``--bound`` the user
gave.

**On a bound** (``bound_hits``, ``final_hits``): a gain within 2 % of an edge of its
box on the log scale (``|log(gain / edge)| <= log(1 + AT_BOUND_FRACTION)``, the PSO's
own coordinate), or whose box side was widened the most times allowed (the widening ran to
its cap: the gain ran away rather than settled).  Only a gain on a declared limit is
accepted there; the others are reported and a seed study refuses their seed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.control import registry
from autopilot.control.layout import CHANNELS
from autopilot.tuning.header_values import sig6
from autopilot.tuning.pso import Bounds, PsoProgress, PsoResult, PsoSettings, minimise
from autopilot.tuning.step_tests import STAGE_CHANNELS

AT_BOUND_FRACTION = 0.02
"""A gain within this fraction of an edge (a log-scale distance of log(1.02)) is on it."""
WIDEN_FACTOR = 4.0
"""A bound the best hits moves outward by this factor (4 rounds: up to 2 * 4**4 = 512x
the hand gain either way from the factor-2 box)."""
MAX_WIDENINGS = 4
"""Default widening budget per stage (``TuneSettings.max_widenings``)."""

WHY = {"user": "a --bound override", "physical": "a declared limit",
       "widenings": "no widenings left", "cap": "its side was widened to the cap"}
"""``BoundHit.fixed`` codes and what they mean."""


def default_bounds(controller: str, channel: str, term: str) -> tuple[float, float]:
    """The documented search range of one gain (its controller's ``search_bounds``)."""
    return registry.spec(controller).bounds(channel, term)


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


def stage_gain_names(controller: str, stage: str) -> list[str]:
    """"channel.term" of each searched gain of a stage, in ``stage_indices`` order."""
    terms = registry.spec(controller).terms
    return [f"{ch}.{t}" for ch in STAGE_CHANNELS[stage] for t in terms]


def stage_bounds(controller: str, stage: str,
                 overrides: Mapping[str, tuple[float, float]] | None = None) -> Bounds:
    """Log-scaled ``Bounds`` of a stage's searched gains (``stage_indices`` order).

    ``overrides`` maps "channel.term" to (lower, upper); ValueError if one is unknown,
    not positive or not increasing.
    """
    overrides = dict(overrides or {})
    check_overrides(controller, overrides)
    lo, hi = [], []
    for name in stage_gain_names(controller, stage):
        ch, _, t = name.partition(".")
        a, b = overrides.get(name, default_bounds(controller, ch, t))
        lo.append(a)
        hi.append(b)
    return Bounds(np.array(lo), np.array(hi), np.ones(len(lo), dtype=bool))


def stage_limits(controller: str, stage: str) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) limits the widening never crosses, per searched gain: the
    controller's declared limits, else (0, inf)."""
    spec = registry.spec(controller)
    lo, hi = [], []
    for name in stage_gain_names(controller, stage):
        ch, _, t = name.partition(".")
        a, b = spec.limit(ch, t)
        lo.append(a)
        hi.append(b)
    return np.array(lo), np.array(hi)


def bound_hits(x: np.ndarray, bounds: Bounds) -> list[tuple[int, str]]:
    """(dimension, "lower"/"upper") of each coordinate within ``AT_BOUND_FRACTION`` of an
    edge of its box on the log scale (the nearer edge if both are)."""
    near = math.log1p(AT_BOUND_FRACTION)
    out = []
    for d, v in enumerate(x):
        to_lower = math.log(float(v) / float(bounds.lower[d]))
        to_upper = math.log(float(bounds.upper[d]) / float(v))
        if min(to_lower, to_upper) > near:
            continue
        out.append((d, "lower" if to_lower <= to_upper else "upper"))
    return out


def at_limit(bounds: Bounds, limits: tuple[np.ndarray, np.ndarray], d: int,
             side: str) -> bool:
    """True if bound ``side`` of dimension ``d`` already sits on its declared limit."""
    if side == "lower":
        return bool(bounds.lower[d] <= limits[0][d])
    return bool(bounds.upper[d] >= limits[1][d])


@dataclass(frozen=True)
class BoundHit:
    """A tuned gain on a bound (module docstring).

    ``fixed`` says why the bound did not move on: "user" (a ``--bound`` override),
    "physical" (a limit the controller declares), "widenings" (the stage's budget was
    used up) or "cap" (that side was widened ``max_widenings`` times: the gain ran away).
    """

    gain: str
    side: str
    bound: float
    value: float
    fixed: str

    def header(self) -> dict[str, Any]:
        return {"gain": self.gain, "side": self.side, "bound": sig6(self.bound),
                "value": sig6(self.value), "fixed": self.fixed}

    def text(self) -> str:
        return (f"{self.gain} = {self.value:.6g} is on its {self.side} search bound "
                f"{self.bound:.6g} ({WHY[self.fixed]})")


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
    """PSO over ``bounds``; while the best is on a bound (``bound_hits``) that may move
    (not ``fixed``, not on its ``limits``), widen that bound by ``WIDEN_FACTOR`` (clipped
    to the limit) and run again from the best found (seeded with it and ``seeds``), at
    most ``max_widenings`` times.  ``report`` gets progress with the iteration counted
    over all rounds."""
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
                   if not fixed[d] and not at_limit(bounds, limits, d, side)]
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
            widened.append({"gain": names[d], "side": side, "from": sig6(old),
                            "to": sig6(new), "after_iteration": iterations})
        bounds = Bounds(lower, upper, bounds.log_scale)
        seeds = np.vstack((best, np.clip(start, lower, upper)))
    return WideningSearch(out, bounds, iterations, evaluations, tuple(widened),
                          np.concatenate(histories))


def final_hits(x: np.ndarray, bounds: Bounds, names: list[str], user: np.ndarray,
               limits: tuple[np.ndarray, np.ndarray], widened: tuple[dict[str, Any], ...],
               max_widenings: int) -> list[BoundHit]:
    """Every gain of ``x`` on a bound of its final box (module docstring), with why it
    stayed there."""
    counts: dict[tuple[str, str], int] = {}
    for w in widened:
        counts[w["gain"], w["side"]] = counts.get((w["gain"], w["side"]), 0) + 1
    near = dict(bound_hits(x, bounds))
    out = []
    for d, name in enumerate(names):
        for side in ("lower", "upper"):
            capped = max_widenings > 0 and counts.get((name, side), 0) >= max_widenings
            if near.get(d) != side and not capped:
                continue
            if at_limit(bounds, limits, d, side) and near.get(d) == side:
                fixed = "physical"
            elif user[d]:
                fixed = "user"
            elif capped:
                fixed = "cap"
            else:
                fixed = "widenings"
            b = bounds.lower[d] if side == "lower" else bounds.upper[d]
            out.append(BoundHit(name, side, float(b), float(x[d]), fixed))
    return out
