"""`autopilot step-response`: the tuning stages' step tests, ITAE table and plot (Fig. 5).

    autopilot step-response [--controller NAME|all] [--plant paper|full]
                            [--gains FILE] [--sim-params FILE] [--plot FILE.png] [--json]

Each controller flies the inner step test (altitude +1 m, roll 0.1 rad, pitch 0.1 rad,
yaw 0.2 rad from a 5 m hover, outer loop off) and the outer one (1 m north and east,
outer loop on).  The table gives each channel's ITAE (eq. 40) from the stage that scores
it (z, roll, pitch, yaw: inner; x, y: outer) and their total, the paper's Fig. 5.
``--controller all`` (the default; ``both`` is accepted for it) flies every registered
controller.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from autopilot.cli.options import (
    OptionError,
    add_sensors_option,
    sensing_name,
    sensors_from_args,
    sim_params_from_args,
)
from autopilot.control import registry
from autopilot.control.gains import Gains, GainsFileError, default_gains, load_gains_file
from autopilot.control.layout import CHANNELS
from autopilot.tuning.step_tests import (
    STAGE_CHANNELS,
    STAGES,
    StepExperiment,
    experiment_per_channel,
    fly_step,
    make_experiment,
)
from sim.params import SimParams
from sim.sensor_params import SensorParams

ALL = "all"
ALL_ALIASES = (ALL, "both")  # "both" from when there were two controllers
UNITS = {"x": "m s^2", "y": "m s^2", "z": "m s^2", "roll": "rad s^2", "pitch": "rad s^2",
         "yaw": "rad s^2"}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise OptionError(message)


@dataclass(frozen=True)
class StageRun:
    """One controller's run of one stage: experiment, time series and ITAE."""

    experiment: StepExperiment
    t_s: np.ndarray
    log: np.ndarray
    cost: float
    per_channel: np.ndarray


@dataclass(frozen=True)
class ControllerReport:
    """Both stages of one controller and the Fig. 5 numbers."""

    gains: Gains
    source: str
    runs: dict[str, StageRun]

    def itae(self) -> dict[str, float]:
        """Each channel's ITAE from the stage that scores it."""
        out = {}
        for stage, run in self.runs.items():
            for ch in STAGE_CHANNELS[stage]:
                out[ch] = float(run.per_channel[CHANNELS.index(ch)])
        return out

    def total(self) -> float:
        return float(sum(self.itae().values()))


def run_controller(controller: str, gains: Gains, source: str, plant: str,
                   params: SimParams, sensors: SensorParams | None = None,
                   sensing: str = "ideal", seed: int = 0) -> ControllerReport:
    """Fly both stages for one controller (ITAE from ``itae_run``, log from the loop);
    on estimates with ``sensors`` (their noise drawn from ``seed``)."""
    runs = {}
    for stage in STAGES:
        exp = make_experiment(stage, controller, plant, params, sensors=sensors,
                              sensing=sensing, sensor_seed=seed)
        cost, per = experiment_per_channel(exp, gains)
        t, log = fly_step(exp, gains)
        runs[stage] = StageRun(exp, t, log, cost, per)
    return ControllerReport(gains, source, runs)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="autopilot step-response",
                description="Fly the tuning step tests and print the per-channel ITAE.")
    p.add_argument("--controller", default=ALL,
                   help=f"{registry.choices_text()} or {ALL} (default {ALL})")
    p.add_argument("--plant", default="paper", help="paper or full (default paper)")
    p.add_argument("--gains", metavar="FILE", help="gains YAML (default: shipped gains)")
    p.add_argument("--sim-params", metavar="FILE", help="vehicle YAML")
    add_sensors_option(p, "ideal")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed (default 0)")
    p.add_argument("--plot", metavar="FILE.png", help="write the step responses to a PNG")
    p.add_argument("--json", action="store_true", help="print the ITAE figures as JSON")
    return p


def _gains_for(args: argparse.Namespace, controllers: list[str]) -> dict[str, tuple[Gains, str]]:
    sections: dict[str, Gains] = {}
    if args.gains:
        try:
            sections = load_gains_file(args.gains)
        except GainsFileError as exc:
            raise OptionError(str(exc)) from None
        if not set(controllers) & set(sections):
            raise OptionError(f"{args.gains}: no section for {' or '.join(controllers)}")
    return {c: (sections[c], args.gains) if c in sections else (default_gains(c), "shipped")
            for c in controllers}


def table_text(reports: dict[str, ControllerReport]) -> str:
    """Plain-text per-channel ITAE table with a total row."""
    names = list(reports)
    head = f"{'channel':<8} {'unit':<8}" + "".join(f"{n:>12}" for n in names)
    lines = [head, "-" * len(head)]
    for ch in CHANNELS:
        lines.append(f"{ch:<8} {UNITS[ch]:<8}"
                     + "".join(f"{reports[n].itae()[ch]:>12.5g}" for n in names))
    lines.append("-" * len(head))
    lines.append(f"{'total':<8} {'':<8}" + "".join(f"{reports[n].total():>12.5g}"
                                                    for n in names))
    return "\n".join(lines)


def summary(reports: dict[str, ControllerReport], plant: str,
            sensing: str = "ideal") -> dict[str, Any]:
    """The --json document."""
    return {"plant": plant, "sensors": sensing, "controllers": {
        n: {"itae": r.itae(), "total": r.total(), "gains": r.source,
            "stage_costs": {s: run.cost for s, run in r.runs.items()}}
        for n, r in reports.items()}}


def plot(reports: dict[str, ControllerReport], path: Path, plant: str,
         sensing: str = "ideal") -> None:
    """3x3 figure: x, y, z; roll, pitch, yaw (response and reference); ITAE bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from autopilot.plots import save_figure

    fig = plt.figure(figsize=(13, 10))
    grid = fig.add_gridspec(3, 3)
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = {s.name: palette[s.ctrl_type % len(palette)] for s in registry.CONTROLLERS}
    labels = {"x": "x north (m)", "y": "y east (m)", "z": "altitude (m)",
              "roll": "roll (rad)", "pitch": "pitch (rad)", "yaw": "yaw (rad)"}
    for k, ch in enumerate(CHANNELS):
        ax = fig.add_subplot(grid[k // 3, k % 3])
        stage = "outer" if ch in STAGE_CHANNELS["outer"] else "inner"
        for name, rep in reports.items():
            run = rep.runs[stage]
            value, target = _series(run, ch)
            t = np.concatenate(([0.0], run.t_s))
            ax.plot(t, value, color=styles.get(name), label=f"{name}")
            ax.plot(t, target, color=styles.get(name), ls="--", lw=0.8,
                    label=f"{name} command" if ch in ("roll", "pitch") else None)
        ax.set_title(f"{labels[ch]}  [{stage} stage]", fontsize=10)
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=8)
    ax = fig.add_subplot(grid[2, :])
    width = 0.8 / max(1, len(reports))
    for j, (name, rep) in enumerate(reports.items()):
        vals = [rep.itae()[ch] for ch in CHANNELS]
        ax.bar(np.arange(6) + j * width, vals, width, color=styles.get(name),
               label=f"{name} (total {rep.total():.4g})")
    ax.set_xticks(np.arange(6) + width * (len(reports) - 1) / 2, CHANNELS)
    ax.set_yscale("log")
    ax.set_ylabel("ITAE (unit s^2)")
    ax.set_title("ITAE per channel (eq. 40), cf. the paper's Fig. 5", fontsize=10)
    ax.legend(fontsize=8)
    fig.suptitle(f"Step responses on the {plant} plant ({sensing} sensing)")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)


def _series(run: StageRun, ch: str) -> tuple[np.ndarray, np.ndarray]:
    """(response, target) of one channel with the start state prepended; altitude up."""
    exp, log = run.experiment, run.log
    n = len(run.t_s)
    x0 = exp.x0
    if ch in ("x", "y", "z"):
        i = CHANNELS.index(ch)
        sign = -1.0 if ch == "z" else 1.0
        value = sign * np.concatenate(([x0[i]], log[:, i]))
        target = sign * np.concatenate(([exp.ref[0, i]], exp.ref[:n, i]))
        return value, target
    i = {"roll": 6, "pitch": 7, "yaw": 8}[ch]
    start = float(_euler0(exp)[i - 6])
    value = np.concatenate(([start], log[:, i]))
    if ch == "yaw":
        target = np.concatenate(([exp.ref[0, 9]], exp.ref[:n, 9]))
    else:
        cmd = log[:, 17 if ch == "roll" else 18]
        target = np.concatenate(([cmd[0] if n else 0.0], cmd))
    return value, target


def _euler0(exp: StepExperiment) -> tuple[float, float, float]:
    if exp.plant == "full":
        from sim.rigid_body import quat_to_euler

        return quat_to_euler(exp.x0[6], exp.x0[7], exp.x0[8], exp.x0[9])
    return float(exp.x0[6]), float(exp.x0[7]), float(exp.x0[8])


def main(argv: list[str] | None = None) -> int:
    """Entry point; 2 for bad options."""
    try:
        args = build_parser().parse_args(argv)
        if args.controller in ALL_ALIASES:
            controllers = list(registry.names())
        elif args.controller in registry.names():
            controllers = [args.controller]
        else:
            raise OptionError(f"unknown controller '{args.controller}' "
                              f"({registry.choices_text().replace(' or ', ', ')} or {ALL})")
        if args.plant not in ("paper", "full"):
            raise OptionError(f"unknown plant '{args.plant}' (choose paper or full)")
        gains = _gains_for(args, controllers)
        params = sim_params_from_args(args)
        sensors, sensing = sensors_from_args(args), sensing_name(args)
        if args.plot and not Path(args.plot).parent.is_dir():
            raise OptionError(f"--plot {args.plot}: directory does not exist")
    except OptionError as exc:
        print(f"autopilot step-response: error: {exc}", file=sys.stderr)
        return 2
    reports = {c: run_controller(c, g, src, args.plant, params, sensors, sensing, args.seed)
               for c, (g, src) in gains.items()}
    if args.plot:
        plot(reports, Path(args.plot), args.plant, sensing)
    if args.json:
        print(json.dumps(summary(reports, args.plant, sensing), indent=2))
    else:
        print(f"ITAE of the step tests on the {args.plant} plant (eq. 40, 10 s; "
              f"{sensing} sensing)")
        print(table_text(reports))
        if args.plot:
            print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
