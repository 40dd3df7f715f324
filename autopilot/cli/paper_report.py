"""The files `autopilot paper` writes: CSV and Markdown tables, results.json, report.md.

Every number comes from the study's runs (``autopilot.cli.paper``); this module only
formats them.  Each file is written whole or not at all (``autopilot.files``).
"""

from __future__ import annotations

import csv
import datetime as _dt
import hashlib
import io
import json
import os
import platform
import subprocess
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from autopilot.control import registry
from autopilot.control.gains import Gains
from autopilot.control.layout import CHANNELS
from autopilot.files import write_atomic

TRACK_COLUMNS = ("figure", "paper", "mission", "controller", "plant", "completed",
                 "stop_reason", "duration_s", "rms_error_m", "max_error_m", "itae",
                 "saturated_s", "items_reached")


@dataclass(frozen=True)
class GainsSource:
    """Gains of one controller, the file they were read from and that file's bytes."""

    gains: Gains
    path: Path
    raw: bytes

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.raw).hexdigest()


@dataclass(frozen=True)
class StudyResult:
    """Everything the study measured (``autopilot.cli.paper.run_study``)."""

    controllers: tuple[str, ...]
    plants: tuple[str, ...]
    gains: dict[str, GainsSource]
    seed_spreads: dict[str, dict[str, Any]]      # from --tune; else from the gains headers
    steps: dict[str, dict[str, Any]]             # plant -> controller -> ControllerReport
    tracks: list[dict[str, Any]]                 # one row per flight (fly --json + figure)
    robustness: dict[str, Any] | None            # campaign.summary.summarize, if given
    robustness_dir: str | None
    wall_s: dict[str, float]                     # part -> seconds
    command: list[str]
    sensing: str = "ideal"                       # what the controllers flew on


def step_rows(result: StudyResult) -> list[dict[str, Any]]:
    """One row per plant x controller: each channel's ITAE (Fig. 5) and the total."""
    rows = []
    for plant, reports in result.steps.items():
        for c, rep in reports.items():
            itae = rep.itae()
            rows.append({"plant": plant, "controller": c, **{ch: itae[ch] for ch in CHANNELS},
                         "total": rep.total()})
    return rows


def _csv(rows: list[dict[str, Any]], columns: tuple[str, ...]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in r.items()})
    return buf.getvalue()


def step_markdown(result: StudyResult) -> str:
    """Fig. 5 as one table per plant (ITAE per channel, unit s^2 of the channel's unit)."""
    rows = step_rows(result)
    out = []
    for plant in result.plants:
        mine = [r for r in rows if r["plant"] == plant]
        out += [f"**{plant} plant**", "",
                "| channel | " + " | ".join(r["controller"] for r in mine) + " |",
                "|---|" + "---:|" * len(mine)]
        for ch in (*CHANNELS, "total"):
            out.append(f"| {ch} | " + " | ".join(f"{r[ch]:.5g}" for r in mine) + " |")
        out.append("")
    return "\n".join(out)


def track_markdown(result: StudyResult) -> str:
    """The tracking metrics: one row per mission x plant x controller."""
    out = ["| figure | mission | plant | controller | completed | time (s) | rms (m) "
           "| max (m) | ITAE | saturated (s) |",
           "|---|---|---|---|---|---:|---:|---:|---:|---:|"]
    for r in result.tracks:
        done = "yes" if r["completed"] else f"no ({r['stop_reason']})"
        out.append(f"| {r['figure']} | {r['mission']} ({r['paper']}) | {r['plant']} "
                   f"| {r['controller']} | {done} | {r['duration_s']:.1f} "
                   f"| {r['rms_error_m']:.4f} | {r['max_error_m']:.4f} | {r['itae']:.4g} "
                   f"| {r['saturated_s']:.2f} |")
    return "\n".join(out) + "\n"


def versions() -> dict[str, str]:
    """Project version (and git commit when run from a checkout), Python and key libraries."""
    out = {"project": _version("tricopter-autopilot"), "python": platform.python_version()}
    for lib in ("numpy", "numba", "pymavlink"):
        out[lib] = _version(lib)
    commit = _git_commit()
    if commit:
        out["git_commit"] = commit
    return out


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def _git_commit() -> str | None:
    """HEAD of the checkout the package runs from ("+dirty" if modified), else None."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "--short=12", "HEAD"],
                              capture_output=True, text=True, timeout=10, check=True)
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def gains_markdown(result: StudyResult) -> str:
    """Which gains flew: file, SHA-256, how they were tuned (seeds, best seed, ITAE)."""
    out = ["| controller | file | SHA-256 | tuned | PSO seed(s) | kept seed | stage ITAE "
           "after | gains on a bound |", "|---|---|---|---|---|---:|---|---|"]
    for c in result.controllers:
        src = result.gains[c]
        head = src.gains.tuning
        spread = result.seed_spreads.get(c) or head.get("seed_study")
        seeds = ", ".join(map(str, spread["seeds"])) if spread else str(head.get("seed", "-"))
        stages = head.get("stages") or {}
        costs = ", ".join(f"{k} {v['cost_after']:.5g}" for k, v in stages.items()) or "-"
        hits = ", ".join(f"{h['gain']} ({h['fixed']})" for h in head.get("at_bound", []))
        out.append(f"| {c} | `{src.path}` | `{src.sha256[:16]}` | {head.get('date', 'hand')} "
                   f"| {seeds} | {head.get('seed', '-')} | {costs} | {hits or 'none'} |")
    return "\n".join(out) + "\n"


def seeds_markdown(result: StudyResult) -> str:
    """How far apart the tuning seeds landed, per controller (when known)."""
    out = []
    for c in result.controllers:
        spread = result.seed_spreads.get(c) or result.gains[c].gains.tuning.get("seed_study")
        if not spread:
            continue
        out += [f"**{c}**: seeds {', '.join(map(str, spread['seeds']))}, kept seed "
                f"{spread['best_seed']} (the lowest total ITAE among the seeds that fly the "
                "acceptance manoeuvres).", ""]
        for seed, why in (spread.get("rejected") or {}).items():
            out.append(f"- seed {seed} not kept: {'; '.join(why)}")
        if spread.get("rejected"):
            out.append("")
        out += ["| stage | final ITAE min | median | max |", "|---|---:|---:|---:|"]
        for st, v in spread["cost_spread"].items():
            out.append(f"| {st} | {v['min']:.5g} | {v['median']:.5g} | {v['max']:.5g} |")
        out += ["", "| gain | kept | min | median | max | max/min |",
                "|---|---:|---:|---:|---:|---:|"]
        for name, g in spread["gains"].items():
            out.append(f"| {name} | {g['best']:.5g} | {g['min']:.5g} | {g['median']:.5g} "
                       f"| {g['max']:.5g} | {g['max_over_min']:.3g} |")
        out.append("")
    return "\n".join(out)


def report_markdown(result: StudyResult, total_wall_s: float) -> str:
    """``report.md``: the whole study on one page."""
    from autopilot.campaign.summary import summary_markdown

    v = versions()
    labels = {c: registry.spec(c).label for c in result.controllers}
    lines = [
        "# The paper's study, regenerated", "",
        f"Command: `{' '.join(result.command)}`  ",
        f"Date: {_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%dT%H:%M:%SZ')}  ",
        f"Project: tricopter-autopilot {v['project']}"
        + (f" (git {v['git_commit']})" if "git_commit" in v else "") + "  ",
        f"Python {v['python']}, numpy {v['numpy']}, numba {v['numba']}, pymavlink "
        f"{v['pymavlink']}; {platform.machine()} with {os.cpu_count()} cores  ",
        f"Controllers: {', '.join(f'{c} ({labels[c]})' for c in result.controllers)}; "
        f"plants: {', '.join(result.plants)}; sensing: {result.sensing} "
        + ("(the true state, the paper's assumption)." if result.sensing == "ideal" else
           "(the controllers fly on the EKF's estimate of modelled sensors)."), "",
        "## Gains", "", gains_markdown(result),
        "Flights: no wind, random seed 0 (the same flights as `autopilot fly MISSION "
        "--controller C --plant P`); step tests as `autopilot step-response`.", "",
    ]
    seeds = seeds_markdown(result)
    if seeds:
        lines += ["### How far apart the tuning seeds landed", "", seeds]
    lines += ["## Fig. 5: step-response ITAE (eq. 40)", "",
              "Inner stage (outer loop off, from a 5 m hover): altitude +1 m, roll and pitch "
              "0.1 rad, yaw 0.2 rad; outer stage: 1 m north and east.  Each channel's ITAE "
              "is from the stage that scores it.  `fig5_itae.csv` has every digit.", "",
              step_markdown(result)]
    for plant in result.plants:
        lines += [f"![step responses, {plant} plant](fig5_steps_{plant}.png)", ""]
    lines += ["## Figs. 6-8: tracks", ""]
    seen = []
    for r in result.tracks:
        key = (r["figure"], Path(r["file"]).stem, r["plant"])
        if key not in seen:
            seen.append(key)
    for fig, stem, plant in seen:
        lines += [f"![{fig} {stem} {plant}]({fig}_{stem}_{plant}.png)", ""]
    lines += ["## Tables 2-3, eqs. 41-42: tracking metrics", "",
              "rms and max: 3-D distance to the reference, m; ITAE: eq. 40 over the flight. "
              "`tracking.csv` has every digit.", "", track_markdown(result)]
    if result.robustness is not None:
        body = summary_markdown(result.robustness, "")
        body = body.split("\n", 1)[1].replace("\n## ", "\n### ")
        lines += ["## Robustness (the study the paper does not make)", "",
                  f"From `{result.robustness_dir}/flights.parquet` (an `autopilot campaign` "
                  "run).", body]
    lines += ["## Wall time", "", "| part | s |", "|---|---:|"]
    lines += [f"| {k} | {s:.1f} |" for k, s in result.wall_s.items()]
    lines += [f"| whole study | {total_wall_s:.1f} |", ""]
    return "\n".join(lines)


def results_json(result: StudyResult, total_wall_s: float) -> str:
    """Every number of the study at full precision."""
    doc = {
        "command": result.command, "versions": versions(), "sensors": result.sensing,
        "gains": {c: {"file": str(s.path), "sha256": s.sha256, "seed": s.gains.tuning.get("seed"),
                      "seed_study": result.seed_spreads.get(c)
                      or s.gains.tuning.get("seed_study")}
                  for c, s in result.gains.items()},
        "step_itae": step_rows(result),
        "tracking": [{k: r[k] for k in TRACK_COLUMNS} for r in result.tracks],
        "robustness": result.robustness,
        "wall_s": {**result.wall_s, "whole study": total_wall_s},
    }
    return json.dumps(doc, indent=2, default=_plain)


def _plain(value: Any) -> Any:
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"not JSON: {type(value).__name__}")


def write_outputs(out: Path, result: StudyResult, total_wall_s: float) -> list[Path]:
    """Write the tables, results.json and report.md into ``out``; returns the paths."""
    files = {
        "fig5_itae.csv": _csv(step_rows(result), ("plant", "controller", *CHANNELS, "total")),
        "fig5_itae.md": step_markdown(result),
        "tracking.csv": _csv(result.tracks, TRACK_COLUMNS),
        "tracking.md": track_markdown(result),
        "results.json": results_json(result, total_wall_s),
        "report.md": report_markdown(result, total_wall_s),
    }
    paths = []
    for name, text in files.items():
        write_atomic(out / name, text)
        paths.append(out / name)
    print(f"autopilot paper: {len(result.tracks)} flights, "
          f"{sum(len(r) for r in result.steps.values())} step-test pairs in "
          f"{total_wall_s:.1f} s", file=sys.stderr)
    return paths
