"""`autopilot tune`: two-stage PSO tuning of one controller against the step-test ITAE.

    autopilot tune --controller NAME [--stage inner|outer|both] [--plant paper|full]
                   [--objective robust|paper] [--robust-plant none|paper|full]
                   [--swarm 30] [--iterations 1000]
                   [--patience N] [--seed N | --seeds LIST [--no-acceptance]] [--workers N]
                   [--scheduler ADDRESS]
                   [--gains FILE] [--bound CH.TERM=LO:HI ...] [--no-ceilings]
                   [--out FILE.yaml] [--json] [--quiet]

NAME is a registered controller (``control.registry``).  Writes a gains file that
``--gains`` accepts.  Bad options, or a Dask cluster that cannot be started or reached,
exit 2 with a one-line message.

``--workers 1`` (default) evaluates the swarm in this process (numba threads, no Dask);
``--workers N`` > 1 on an embedded Dask LocalCluster of N one-thread processes;
``--scheduler tcp://HOST:PORT`` on a running cluster (``dask scheduler`` and ``dask
worker ADDRESS --nworkers N --nthreads 1``).  The same seed gives the same gains.
``--seeds 0-4`` tunes once per seed, prints how far apart the seeds landed (final ITAE
and every gain) and writes the lowest-cost seed's gains that fly the acceptance
manoeuvres (``tuning.seed_study``, ``tuning.acceptance``).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from pathlib import Path
from typing import Any, NoReturn

from autopilot.cli.options import (
    OptionError,
    add_sensors_option,
    sensing_name,
    sensors_from_args,
    sim_params_from_args,
)
from autopilot.control import registry
from autopilot.control.gains import Gains, GainsFileError, gains_to_yaml, load_gains_file
from autopilot.files import write_atomic
from autopilot.tuning.acceptance import acceptance_failures, wind_missions
from autopilot.tuning.bounds import MAX_WIDENINGS, WIDEN_FACTOR
from autopilot.tuning.disturbances import OBJECTIVES
from autopilot.tuning.pso import PsoProgress, PsoSettings
from autopilot.tuning.seed_study import SeedStudy, parse_seeds, tune_seeds
from autopilot.tuning.tune import TuneResult, TuneSettings, tune
from sim.params import SimParams

STAGE_CHOICES = {"inner": ("inner",), "outer": ("outer",), "both": ("inner", "outer")}


class _Parser(argparse.ArgumentParser):
    """argparse that raises OptionError instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        raise OptionError(message)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="autopilot tune", description="PSO tuning of a controller against "
                "the ITAE of the two-stage step tests (paper eq. 40, Table 1).")
    p.add_argument("--controller", required=True, help=registry.choices_text())
    p.add_argument("--stage", default="both", help="inner, outer or both (default both)")
    p.add_argument("--plant", default="paper", help="plant to tune on: paper or full")
    p.add_argument("--robust-plant", default="full",
                   help="also fly each particle through the combined step test (x, y, "
                        "altitude, yaw at once) on this plant and add its ITAE: none, paper "
                        "or full (default full)")
    p.add_argument("--objective", default="robust",
                   help="robust (default): the step tests plus flights in wind in both "
                        "stages; paper: the step tests only, as the paper's eq. 40")
    add_sensors_option(p, "ideal")
    p.add_argument("--swarm", type=int, default=30, help="swarm size (default 30)")
    p.add_argument("--iterations", type=int, default=1000,
                   help="maximum iterations per stage (default 1000)")
    p.add_argument("--patience", type=int, default=None,
                   help="stop a stage after N iterations without improvement (default off)")
    p.add_argument("--seed", type=int, default=None, help="random seed (default 0)")
    p.add_argument("--seeds", metavar="LIST",
                   help="tune once per seed (e.g. 0-4 or 1,5,9), report the spread of the "
                        "final ITAE and of each gain, and write the best run's gains "
                        "that pass the acceptance manoeuvres")
    p.add_argument("--missions", metavar="DIR", default="missions",
                   help="with --seeds: the folder holding square.yaml and "
                        "figure_eight_pid.yaml, which the acceptance flies in wind "
                        "(default missions, the project's)")
    p.add_argument("--no-acceptance", action="store_true",
                   help="with --seeds: keep the lowest-cost seed without flying the "
                        "acceptance manoeuvres")
    p.add_argument("--workers", type=int, default=1,
                   help="1 (default): evaluate the swarm in this process (numba threads); "
                        "N > 1: on a local Dask cluster of N one-thread processes; with "
                        "--scheduler: Dask workers to wait for")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="evaluate the swarm on a running Dask cluster, e.g. "
                        "tcp://10.0.0.5:8786 (same result as in this process)")
    p.add_argument("--gains", metavar="FILE",
                   help="start from these gains (default: autopilot/gains/hand.yaml)")
    p.add_argument("--sim-params", metavar="FILE", help="vehicle YAML to tune against")
    p.add_argument("--bound", action="append", default=[], metavar="CH.TERM=LO:HI",
                   help="override one gain's search range, e.g. roll.kp=5:300 (repeatable)")
    p.add_argument("--max-widenings", type=int, default=MAX_WIDENINGS,
                   help="times a stage may widen a search bound its best gain sits on, "
                        f"by x{WIDEN_FACTOR:g} each (default {MAX_WIDENINGS}; 0 = fixed "
                        "bounds); --bound ranges are never widened")
    p.add_argument("--no-ceilings", action="store_true",
                   help="fly every particle's step tests to the end, even once its ITAE "
                        "exceeds its personal best (same result, slower; for checking)")
    p.add_argument("--out", metavar="FILE", help="gains file to write "
                   "(default tuned_<controller>.yaml)")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def parse_bound(text: str) -> tuple[str, tuple[float, float]]:
    """'roll.kp=5:300' -> ('roll.kp', (5.0, 300.0)); OptionError if malformed."""
    key, eq, rng = text.partition("=")
    lo, colon, hi = rng.partition(":")
    try:
        if not (eq and colon):
            raise ValueError
        bounds = (float(lo), float(hi))
    except ValueError:
        raise OptionError(f"--bound '{text}': expected CH.TERM=LO:HI, e.g. roll.kp=5:300"
                          ) from None
    return key.strip(), bounds


def settings_from_args(args: argparse.Namespace) -> TuneSettings:
    """TuneSettings from parsed options; OptionError for any bad value."""
    if args.controller not in registry.names():
        raise OptionError(f"unknown controller '{args.controller}' "
                          f"(choose {registry.choices_text()})")
    if args.stage not in STAGE_CHOICES:
        raise OptionError(f"unknown stage '{args.stage}' (choose inner, outer or both)")
    if args.plant not in ("paper", "full"):
        raise OptionError(f"unknown plant '{args.plant}' (choose paper or full)")
    robust = args.robust_plant
    if robust not in ("none", "paper", "full"):
        raise OptionError(f"unknown --robust-plant '{robust}' (none, paper or full)")
    robust_plants = () if robust == "none" else (robust,)
    if args.objective not in OBJECTIVES:
        raise OptionError(f"unknown --objective '{args.objective}' "
                          f"({' or '.join(OBJECTIVES)})")
    for name, value in (("--swarm", args.swarm), ("--iterations", args.iterations),
                        ("--workers", args.workers)):
        if value < 1:
            raise OptionError(f"{name} must be >= 1, got {value}")
    if args.max_widenings < 0:
        raise OptionError(f"--max-widenings must be >= 0, got {args.max_widenings}")
    if args.patience is not None and args.patience < 1:
        raise OptionError(f"--patience must be >= 1, got {args.patience}")
    bounds = dict(parse_bound(b) for b in args.bound)
    if args.seeds is not None and args.seed is not None:
        raise OptionError("give --seed or --seeds, not both")
    if args.no_acceptance and args.seeds is None:
        raise OptionError("--no-acceptance goes with --seeds")
    if args.seeds is not None and not args.no_acceptance:
        try:
            wind_missions(args.missions)
        except (OSError, ValueError) as exc:
            raise OptionError(f"--missions: {exc}") from None
    if args.seed is not None and args.seed < 0:
        raise OptionError(f"--seed must be >= 0, got {args.seed}")
    try:
        pso = PsoSettings(swarm_size=args.swarm, max_iterations=args.iterations,
                          patience=args.patience)
        return TuneSettings(controller=args.controller, plant=args.plant,
                            stages=STAGE_CHOICES[args.stage], pso=pso,
                            seed=0 if args.seed is None else args.seed,
                            workers=args.workers, bounds=bounds,
                            robust_plants=robust_plants, ceilings=not args.no_ceilings,
                            scheduler=args.scheduler, max_widenings=args.max_widenings,
                            objective=args.objective, sensors=sensors_from_args(args),
                            sensing=sensing_name(args))
    except ValueError as exc:
        raise OptionError(str(exc)) from None


def seeds_from_args(args: argparse.Namespace) -> tuple[int, ...] | None:
    """The --seeds list, or None for a single run; OptionError if malformed."""
    if args.seeds is None:
        return None
    try:
        return parse_seeds(args.seeds)
    except ValueError as exc:
        raise OptionError(f"--seeds: {exc}") from None


def initial_gains(args: argparse.Namespace) -> Gains | None:
    """The --gains file's section for the controller, or None for the hand gains."""
    if not args.gains:
        return None
    try:
        sections = load_gains_file(args.gains)
    except GainsFileError as exc:
        raise OptionError(str(exc)) from None
    if args.controller not in sections:
        raise OptionError(f"{args.gains}: no '{args.controller}' section")
    return sections[args.controller]


def summary(result: TuneResult, out: Path) -> dict[str, Any]:
    """The --json document: per-stage costs, iterations run, throughput, output file."""
    stages = {s.stage: s.header() for s in result.stages}
    return {
        "controller": result.gains.controller,
        "plant": result.gains.tuning.get("plant"),
        "robust_plants": result.gains.tuning.get("robust_plants"),
        "sensors": result.gains.tuning.get("sensors"),
        "stages": stages,
        "cost_before": {k: v["cost_before"] for k, v in stages.items()},
        "cost_after": {k: v["cost_after"] for k, v in stages.items()},
        "iterations_run": sum(s.iterations for s in result.stages),
        "particle_steps_per_s": round(result.particle_steps_per_s),
        "effective_particle_steps_per_s": round(result.effective_particle_steps_per_s),
        "compile_s": {k: round(v, 3) for k, v in result.compile_s.items()},
        "widened": [w for s in result.stages for w in s.widened],
        "at_bound": [h.header() for h in result.at_bound],
        "gains": gains_table(result),
        "out": str(out),
    }


def gains_table(result: TuneResult) -> list[dict[str, Any]]:
    """One row per searched gain: value, final search range (after any widening), and
    whether it ended on a bound ("lower"/"upper", else None) and why that bound stayed."""
    hits = {h.gain: h for h in result.at_bound}
    rows = []
    for s in result.stages:
        widened = {w["gain"] for w in s.widened}
        for name, (lo, hi) in s.search_range.items():
            ch, _, term = name.partition(".")
            h = hits.get(name)
            rows.append({"stage": s.stage, "gain": name,
                         "value": float(f"{result.gains.get(ch, term):.6g}"),
                         "lower": float(f"{lo:.6g}"), "upper": float(f"{hi:.6g}"),
                         "widened": name in widened,
                         "at_bound": h.side if h else None,
                         "fixed": h.fixed if h else None})
    return rows


def print_gains_table(result: TuneResult) -> None:
    """The gains table on stdout, then a warning line per gain left on a bound."""
    print(f"{'gain':12s} {'value':>10s}   {'search range':23s} note")
    for r in gains_table(result):
        note = []
        if r["widened"]:
            note.append("range widened")
        if r["at_bound"]:
            note.append(f"ON {r['at_bound'].upper()} BOUND ({r['fixed']})")
        rng = f"{r['lower']:.4g} .. {r['upper']:.4g}"
        print(f"{r['gain']:12s} {r['value']:10.5g}   {rng:23s} {', '.join(note)}")
    for h in result.at_bound:
        print(f"warning: {h.text()}: the bound, not the ITAE, chose this gain", file=sys.stderr)


def _run(args: argparse.Namespace, settings: TuneSettings, params: SimParams,
         start: Gains | None, seeds: tuple[int, ...] | None) -> TuneResult | SeedStudy:
    """Tune (once, or once per seed) with a rich progress bar on stderr unless --quiet."""
    def go(progress: Any) -> TuneResult | SeedStudy:
        if seeds is None:
            return tune(settings, params, start, progress)
        return tune_seeds(settings, seeds, params, start, progress,
                          on_seed=None if args.json else _print_seed,
                          accept=None if args.no_acceptance else functools.partial(
                              acceptance_failures, missions=wind_missions(args.missions)))

    if args.quiet:
        return go(None)
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("best {task.fields[best]}"), TextColumn("{task.fields[rate]}"),
               TimeElapsedColumn())
    with Progress(*columns, console=Console(stderr=True)) as bar:
        tasks: dict[str, Any] = {}

        def progress(stage: str, p: PsoProgress, rate: float) -> None:
            if stage not in tasks:  # "inner", or "seed S inner" in a --seeds run
                tasks[stage] = bar.add_task(f"{settings.controller} {stage}",
                                            total=settings.pso.max_iterations,
                                            best="-", rate="-")
            bar.update(tasks[stage], completed=p.iteration, best=f"{p.best_cost:.5g}",
                       rate=f"{rate / 1e6:.2f} M particle-steps/s")

        out = go(progress)
        runs = out.results if isinstance(out, SeedStudy) else (out,)
        for r in runs:  # mark early-stopped stages complete
            prefix = "" if seeds is None else f"seed {r.gains.tuning['seed']} "
            for s in r.stages:
                if prefix + s.stage in tasks:
                    bar.update(tasks[prefix + s.stage], total=s.iterations,
                               completed=s.iterations)
        return out


def _print_seed(seed: int, result: TuneResult) -> None:
    """One line per finished seed of a --seeds run."""
    costs = ", ".join(f"{s.stage} {s.cost_before:.5g} -> {s.cost_after:.5g}"
                      for s in result.stages)
    print(f"seed {seed}: {costs}; {len(result.at_bound)} gain(s) on a bound; "
          f"{sum(s.wall_s for s in result.stages):.0f} s", flush=True)


def seed_table_text(spread: dict[str, Any]) -> str:
    """The spread of a --seeds run: final cost per stage, then every gain."""
    lines = [f"seeds {', '.join(map(str, spread['seeds']))}: best seed "
             f"{spread['best_seed']} (total ITAE {spread['total_cost'][spread['best_seed']]:.5g})"]
    for seed, why in spread["rejected"].items():
        lines.append(f"  seed {seed} not kept: {'; '.join(why)}")
    if spread["none_accepted"]:
        lines.append("  warning: no seed passed the acceptance manoeuvres; kept the lowest "
                     "cost")
    for st, c in spread["cost_spread"].items():
        lines.append(f"  {st} final ITAE: min {c['min']:.5g}, median {c['median']:.5g}, "
                     f"max {c['max']:.5g}")
    lines.append(f"{'gain':12s} {'best':>10s} {'min':>10s} {'median':>10s} {'max':>10s} "
                 f"{'max/min':>8s}")
    for name, g in spread["gains"].items():
        lines.append(f"{name:12s} {g['best']:10.5g} {g['min']:10.5g} {g['median']:10.5g} "
                     f"{g['max']:10.5g} {g['max_over_min']:8.3g}")
    return "\n".join(lines)


def _cluster_errors(settings: TuneSettings) -> tuple[type[Exception], ...]:
    """(ClusterError,) when the swarm goes to Dask, else () (Dask is not imported)."""
    if settings.workers == 1 and settings.scheduler is None:
        return ()
    from autopilot.engine.cluster import ClusterError

    return (ClusterError,)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad options)."""
    try:
        args = build_parser().parse_args(argv)
        settings = settings_from_args(args)
        seeds = seeds_from_args(args)
        start = initial_gains(args)
        params = sim_params_from_args(args)
        out = Path(args.out or f"tuned_{settings.controller}.yaml")
        if not out.parent.is_dir():
            raise OptionError(f"--out {out}: directory {out.parent} does not exist")
    except OptionError as exc:
        print(f"autopilot tune: error: {exc}", file=sys.stderr)
        return 2
    try:
        ran = _run(args, settings, params, start, seeds)
    except _cluster_errors(settings) as exc:
        print(f"autopilot tune: error: {exc}", file=sys.stderr)
        return 2
    study = ran if isinstance(ran, SeedStudy) else None
    result = study.best_result if study else ran
    gains = study.best if study else result.gains
    write_atomic(out, gains_to_yaml(gains))  # the shipped gains stay whole
    if args.json:
        doc = summary(result, out)
        if study:
            doc["seed_study"] = study.spread
        print(json.dumps(doc, indent=2))
        for h in result.at_bound:
            print(f"warning: {h.text()}: the bound, not the ITAE, chose this gain",
                  file=sys.stderr)
    else:
        if study:
            print(seed_table_text(study.spread))
            print(f"kept seed {study.spread['best_seed']}:")
        for s in result.stages:
            print(f"{settings.controller} {s.stage}: ITAE {s.cost_before:.5g} -> "
                  f"{s.cost_after:.5g} in {s.iterations} iterations ({s.stop_reason}), "
                  f"{s.wall_s:.1f} s, {s.particle_steps_per_s / 1e6:.2f} M particle-steps/s "
                  f"flown, {s.effective_particle_steps_per_s / 1e6:.2f} M effective "
                  f"({100 * s.pruned_fraction:.0f} % cut short by the ceilings)")
        print_gains_table(result)
        compile_s = result.compile_s.values()
        if compile_s:
            print(f"kernel compile/load (not in the above): {min(compile_s):.1f}-"
                  f"{max(compile_s):.1f} s on {len(compile_s)} worker(s)")
        print(f"wrote {out}")
    return 0 if all(math.isfinite(s.cost_after) for s in result.stages) else 1


if __name__ == "__main__":
    sys.exit(main())
