"""`autopilot paper`: regenerate the paper's whole study in one command.

    autopilot paper [--out DIR]
                    [--tune [--seeds LIST] [--patience N] [--swarm N] [--iterations N]]
                    [--controllers LIST] [--plants LIST] [--gains FILE]
                    [--missions DIR] [--robustness CAMPAIGN_DIR] [--sensors S] [--quiet]

Writes into DIR (default ``paper_study``):

- ``fig5_itae.csv`` / ``.md`` and ``fig5_steps_<plant>.png``: the step tests' ITAE per
  channel (eq. 40) of every controller on every plant, the paper's Fig. 5, flown by
  ``autopilot step-response``'s code;
- ``fig6_point_to_point_<plant>.png``, ``fig7_square_<plant>.png``,
  ``fig8_figure_eight_{pid,ibsm}_<plant>.png``: 3-D and top-down tracks of every
  controller (Figs. 6-8) on the paper's missions (Tables 2-3, eqs. 41-42);
- ``tracking.csv`` / ``.md``: those flights' metrics, flown by ``autopilot fly``'s code
  (no wind, seed 0);
- ``results.json``: every number above at full precision;
- ``report.md``: all of it with the gains used (file and SHA-256, tuning seeds), the
  project version and the wall time of each part, and, with ``--robustness DIR`` (the
  output of ``autopilot campaign missions/campaigns/robustness.yaml``), the robustness
  study's summary.

``--tune`` retunes every controller first (``autopilot tune --seeds LIST`` with
``--patience N``, default seeds 0-4 and patience 100, the shipped gains' settings) and
uses the best seed's gains, written to ``DIR/gains/``; it takes about an hour here.
Without it, the shipped gains (or ``--gains FILE``'s sections) are used and the study
takes about a minute.  ``--sensors realistic|FILE`` flies every part (tuning included) on
estimates instead of the true state (default ideal, the paper's assumption).  Bad
options exit 2 with a one-line message; nothing is written.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from autopilot.cli.options import (
    OptionError,
    add_sensors_option,
    sensing_name,
    sensors_from_args,
)
from autopilot.cli.paper_report import GainsSource, StudyResult, write_outputs
from autopilot.control import registry
from autopilot.control.gains import Gains, GainsFileError, default_gains, load_gains_file

PLANTS = ("paper", "full")
# (figure, mission file stem, what the paper calls it)
PAPER_MISSIONS = (("fig6", "point_to_point", "Table 2"), ("fig7", "square", "Table 3"),
                  ("fig8", "figure_eight_pid", "eq. 41"),
                  ("fig8", "figure_eight_ibsm", "eq. 42"))
DEFAULT_SEEDS = "0-4"
DEFAULT_PATIENCE = 100


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise OptionError(message)


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of `autopilot paper`."""
    p = _Parser(prog="autopilot paper",
                description="Regenerate the paper's study: Fig. 5 ITAE table, Figs. 6-8 "
                            "tracks, tracking metrics, and a report.")
    p.add_argument("--out", default="paper_study", metavar="DIR",
                   help="output folder (default paper_study; created)")
    p.add_argument("--tune", action="store_true",
                   help="retune every controller first (long) and use those gains")
    p.add_argument("--seeds", default=None, metavar="LIST",
                   help=f"PSO seeds for --tune (default {DEFAULT_SEEDS})")
    p.add_argument("--patience", type=int, default=None,
                   help=f"--tune's patience per stage (default {DEFAULT_PATIENCE})")
    p.add_argument("--swarm", type=int, default=None,
                   help="--tune's swarm size (default 30, Table 1)")
    p.add_argument("--iterations", type=int, default=None,
                   help="--tune's maximum iterations per stage (default 1000, Table 1)")
    p.add_argument("--controllers", default=",".join(registry.names()), metavar="LIST",
                   help=f"comma-separated controllers (default {','.join(registry.names())})")
    p.add_argument("--plants", default=",".join(PLANTS), metavar="LIST",
                   help="comma-separated plants (default paper,full)")
    p.add_argument("--gains", metavar="FILE", help="gains YAML whose sections replace the "
                   "shipped gains (not with --tune)")
    p.add_argument("--missions", default="missions", metavar="DIR",
                   help="folder of the paper's mission files (default ./missions)")
    p.add_argument("--robustness", metavar="CAMPAIGN_DIR",
                   help="include this campaign output's summary (its flights.parquet)")
    add_sensors_option(p, "ideal")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


@dataclass(frozen=True)
class PaperOptions:
    """Validated options."""

    out: Path
    controllers: tuple[str, ...]
    plants: tuple[str, ...]
    missions: dict[str, tuple[str, str, Path]]   # stem -> (figure, paper name, file)
    gains: dict[str, GainsSource]                # without --tune
    tune_seeds: tuple[int, ...] | None
    pso: Any   # tuning.pso.PsoSettings for --tune, else None
    robustness: Path | None
    quiet: bool
    sensors: Any = None   # sim.sensor_params.SensorParams, or None: ideal sensing
    sensing: str = "ideal"


def _names(text: str, known: tuple[str, ...], option: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise OptionError(f"{option}: unknown or empty '{text}' (choose from "
                          f"{', '.join(known)})")
    if len(set(names)) != len(names):
        raise OptionError(f"{option}: '{text}' names one twice")
    return names


def shipped_source(controller: str) -> GainsSource:
    """The shipped gains of a controller and the file they come from."""
    ref = resources.files("autopilot") / "gains" / registry.spec(controller).gains_file
    with resources.as_file(ref) as path:
        return GainsSource(default_gains(controller), Path(path), Path(path).read_bytes())


def options_from_args(args: argparse.Namespace) -> PaperOptions:
    """PaperOptions; OptionError for any bad value (before anything runs)."""
    from autopilot.tuning.seed_study import parse_seeds

    controllers = _names(args.controllers, registry.names(), "--controllers")
    plants = _names(args.plants, PLANTS, "--plants")
    tune_only = {"--seeds": args.seeds, "--patience": args.patience, "--swarm": args.swarm,
                 "--iterations": args.iterations}
    given = [k for k, v in tune_only.items() if v is not None]
    if not args.tune and given:
        raise OptionError(f"{given[0]} goes with --tune")
    if args.tune and args.gains:
        raise OptionError("--gains and --tune exclude each other (--tune makes the gains)")
    seeds = pso = None
    if args.tune:
        from autopilot.tuning.pso import PsoSettings

        try:
            seeds = parse_seeds(args.seeds or DEFAULT_SEEDS)
        except ValueError as exc:
            raise OptionError(f"--seeds: {exc}") from None
        for name, value in tune_only.items():
            if name != "--seeds" and value is not None and value < 1:
                raise OptionError(f"{name} must be >= 1, got {value}")
        defaults = PsoSettings()
        pso = PsoSettings(swarm_size=args.swarm or defaults.swarm_size,
                          max_iterations=args.iterations or defaults.max_iterations,
                          patience=args.patience or DEFAULT_PATIENCE)
    folder = Path(args.missions)
    missions = {}
    for fig, stem, name in PAPER_MISSIONS:
        path = folder / f"{stem}.yaml"
        if not path.is_file():
            raise OptionError(f"--missions {folder}: {path.name} not found (the paper's "
                              "missions ship in the project's missions/ folder)")
        missions[stem] = (fig, name, path)
    gains = {c: shipped_source(c) for c in controllers}
    if args.gains:
        try:
            sections = load_gains_file(args.gains)
        except GainsFileError as exc:
            raise OptionError(str(exc)) from None
        raw = Path(args.gains).read_bytes()
        for c in controllers:
            if c in sections:
                gains[c] = GainsSource(sections[c], Path(args.gains), raw)
    robustness = Path(args.robustness) if args.robustness else None
    if robustness is not None and not (robustness / "flights.parquet").is_file():
        raise OptionError(f"--robustness {robustness}: no flights.parquet (give the --out "
                          "folder of an `autopilot campaign` run)")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {out}: exists and is not a folder")
    if not out.parent.is_dir():
        raise OptionError(f"--out {out}: folder {out.parent} does not exist")
    return PaperOptions(out, controllers, plants, missions, gains, seeds, pso,
                        robustness, args.quiet, sensors_from_args(args), sensing_name(args))


Tick = Callable[..., None]   # tick(what, advance=1): one step of the study done


def retune(opts: PaperOptions, tick: Tick) -> tuple[dict[str, GainsSource], dict[str, Any]]:
    """``autopilot tune --seeds`` for every controller: the best gains written to
    ``DIR/gains/<controller>.yaml`` (and read back from it), and each controller's seed
    spread."""
    from autopilot.control.gains import gains_to_yaml
    from autopilot.files import write_atomic
    from autopilot.tuning.seed_study import tune_seeds
    from autopilot.tuning.tune import TuneSettings

    folder = opts.out / "gains"
    folder.mkdir(parents=True, exist_ok=True)
    sources, spreads = {}, {}
    for c in opts.controllers:
        settings = TuneSettings(c, pso=opts.pso, sensors=opts.sensors, sensing=opts.sensing)

        def progress(stage: str, p: Any, _rate: float, c: str = c) -> None:
            tick(f"tune {c} {stage}: iteration {p.iteration}, ITAE {p.best_cost:.5g}",
                 advance=0)

        study = tune_seeds(settings, opts.tune_seeds or (), progress=progress,
                           on_seed=lambda seed, _r, c=c: tick(f"tuned {c} seed {seed}"))
        text = gains_to_yaml(study.best)
        path = folder / registry.spec(c).gains_file
        write_atomic(path, text)
        # fly the gains as written (six digits), so the file and its hash say what flew
        sources[c] = GainsSource(load_gains_file(path)[c], path, text.encode())
        spreads[c] = study.spread
    return sources, spreads


def step_part(opts: PaperOptions, gains: dict[str, Gains], tick: Tick) -> dict[str, Any]:
    """Fig. 5: ``step-response``'s runs, per plant: {plant: {controller: ControllerReport}}."""
    from autopilot.cli.step_response import plot, run_controller
    from sim.params import SimParams

    out = {}
    for plant in opts.plants:
        reports = {}
        for c in opts.controllers:
            reports[c] = run_controller(c, gains[c], "", plant, SimParams(), opts.sensors,
                                        opts.sensing)
            tick(f"step tests {c} {plant}")
        plot(reports, opts.out / f"fig5_steps_{plant}.png", plant, opts.sensing)
        out[plant] = reports
    return out


def track_part(opts: PaperOptions, gains: dict[str, Gains], tick: Tick) -> list[dict[str, Any]]:
    """Figs. 6-8 and the tracking metrics: every mission x plant x controller, flown as
    ``autopilot fly MISSION --controller C --plant P [--sensors S]`` flies it (no wind,
    seed 0)."""
    from autopilot.cli.fly import result_dict
    from autopilot.flight.closed_loop import LOG_POS
    from autopilot.flight.flight import Flight
    from autopilot.flight.fly import fly_mission
    from autopilot.mission.interchange import load_any_mission
    from autopilot.plots import plot_tracks
    from sim.params import SimParams

    rows = []
    for stem, (fig, name, path) in opts.missions.items():
        mission = load_any_mission(path)
        for plant in opts.plants:
            tracks, ref = {}, None
            for c in opts.controllers:
                flight = Flight(plant=plant, controller=c, params=SimParams(),
                                gains=dict(gains), rng=np.random.default_rng(0),
                                sensors=opts.sensors)
                t0 = time.perf_counter()
                rec = fly_mission(mission, flight)
                row = result_dict(rec, mission.name, c, plant, time.perf_counter() - t0,
                                  flight.params)
                rows.append({"figure": fig, "paper": name, "file": str(path), **row})
                tracks[registry.spec(c).label] = rec.log[:, LOG_POS:LOG_POS + 3]
                if ref is None:
                    ref = rec.ref[:, 0:3]
                tick(f"flew {stem} {c} {plant}")
            plot_tracks(opts.out / f"{fig}_{stem}_{plant}.png", tracks, ref,
                        f"{fig.replace('fig', 'Fig. ')}: {mission.name} ({name}), "
                        f"{plant} plant")
    return rows


def _progress(opts: PaperOptions, total: int) -> tuple[AbstractContextManager[Any], Tick]:
    """A rich progress bar over the study's steps (a no-op with --quiet)."""
    if opts.quiet:
        return nullcontext(), lambda _what, advance=1: None
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                   TimeElapsedColumn(), console=Console(stderr=True))
    task = bar.add_task("paper study", total=total)

    def tick(what: str, advance: int = 1) -> None:
        bar.update(task, advance=advance, description=what)

    return bar, tick


def run_study(opts: PaperOptions, argv: list[str]) -> StudyResult:
    """Every part in order, timed; the outputs are written by ``write_outputs``."""
    opts.out.mkdir(parents=True, exist_ok=True)
    n_tune = len(opts.controllers) * len(opts.tune_seeds or ())
    n = len(opts.controllers) * len(opts.plants) * (1 + len(opts.missions)) + n_tune
    bar, tick = _progress(opts, n)
    wall: dict[str, float] = {}
    sources, spreads = dict(opts.gains), {}
    with bar:
        if opts.tune_seeds is not None:
            t0 = time.perf_counter()
            sources, spreads = retune(opts, tick)
            wall["tune"] = time.perf_counter() - t0
        gains = {c: s.gains for c, s in sources.items()}
        t0 = time.perf_counter()
        steps = step_part(opts, gains, tick)
        wall["step tests (Fig. 5)"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        tracks = track_part(opts, gains, tick)
        wall["tracks (Figs. 6-8, tracking metrics)"] = time.perf_counter() - t0
    robustness = None
    if opts.robustness is not None:
        from autopilot.campaign.results import read_flights
        from autopilot.campaign.summary import summarize

        t0 = time.perf_counter()
        robustness = summarize(read_flights(opts.robustness / "flights.parquet"))
        wall["robustness summary"] = time.perf_counter() - t0
    return StudyResult(opts.controllers, opts.plants, sources, spreads, steps, tracks,
                       robustness, str(opts.robustness) if opts.robustness else None,
                       wall, ["autopilot", "paper", *argv], opts.sensing)


def main(argv: list[str] | None = None) -> int:
    """Entry point; 0 when every flight completed, 1 if one did not, 2 for bad options."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        opts = options_from_args(build_parser().parse_args(argv))
    except OptionError as exc:
        print(f"autopilot paper: error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    result = run_study(opts, argv)
    paths = write_outputs(opts.out, result, time.perf_counter() - t0)
    print(f"wrote {', '.join(str(p) for p in paths)}")
    print(f"report: {opts.out / 'report.md'}")
    return 0 if all(r["completed"] for r in result.tracks) else 1


if __name__ == "__main__":
    sys.exit(main())
