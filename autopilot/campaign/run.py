"""Run a campaign: plan the batches, fly them (on Dask or here), save, summarize, plot.

``run_campaign(campaign, out_dir, client=...)`` is the whole of `autopilot campaign`
below the shell.  With a client, kernels are compiled once per worker first (a worker
plugin, ``engine.cluster.warm_up``: the seconds per worker are reported apart from the
flights), then the batches are mapped (``engine.batches.map_batches``); each batch's
rows are saved as it comes back, so an interrupted campaign resumes where it stopped.
Without a client the batches run in this process: the reference a cluster run must
match bit for bit (every column but ``wall_s``).
"""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from distributed import Client

from autopilot.campaign import results
from autopilot.campaign.flights import BatchTask, compile_kernels, fly_batch
from autopilot.campaign.grid import TASK_S, batches, expand
from autopilot.campaign.plots import write_plots
from autopilot.campaign.spec import Campaign
from autopilot.campaign.summary import summarize, summary_markdown
from autopilot.engine.batches import map_batches
from autopilot.engine.cluster import timed, warm_up
from autopilot.files import write_atomic

WARMUP_PLUGIN = "autopilot-campaign-compile"

Progress = Callable[[int, int], None]
"""progress(flights done, flights in all)."""


@dataclass
class CampaignResult:
    """What a run did and wrote."""

    out_dir: Path
    flights: int
    batches: int
    batches_resumed: int
    wall_s: float
    compile_s: dict[str, float]
    summary: dict
    flown: int = 0
    files: list[Path] = field(default_factory=list)

    @property
    def flights_per_s(self) -> float:
        """Flights flown (not resumed) per wall second of the flying phase."""
        return self.flown / self.wall_s if self.wall_s > 0 else 0.0

    def as_dict(self) -> dict:
        """The JSON `--json` prints: the run's figures and the summary."""
        return {"out_dir": str(self.out_dir), "flights": self.flights, "flown": self.flown,
                "batches": self.batches, "batches_resumed": self.batches_resumed,
                "wall_s": self.wall_s, "flights_per_s": self.flights_per_s,
                "compile_s": self.compile_s, "files": [str(p) for p in self.files],
                "summary": self.summary}


def plan(campaign: Campaign, task_s: float = TASK_S) -> list[BatchTask]:
    """The campaign's batches (of about ``task_s`` wall seconds each) as tasks, each
    carrying only the missions it flies."""
    out = []
    for i, group in enumerate(batches(campaign, expand(campaign), task_s)):
        used = {f.mission for f in group}
        out.append(BatchTask(index=i, flights=tuple(group),
                             missions={m: campaign.missions[m] for m in used},
                             gains=dict(campaign.gains), params=campaign.params,
                             max_time_s=campaign.max_time_s))
    return out


def run_campaign(campaign: Campaign, out_dir: str | Path, *, client: Client | None = None,
                 resume: bool = False, progress: Progress | None = None,
                 plots: bool = True, task_s: float = TASK_S) -> CampaignResult:
    """Fly every batch not already saved (``resume``), then write the results.

    ``task_s`` sizes the batches (``grid.batches``); a resumed run needs the same.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = plan(campaign, task_s)
    total = sum(len(t.flights) for t in tasks)
    rows: dict[int, list[dict]] = {}
    if resume:
        for t in tasks:
            saved = results.read_batch(out, t)
            if saved is not None:
                rows[t.index] = saved
    resumed = len(rows)
    done = sum(len(r) for r in rows.values())
    pending = [t for t in tasks if t.index not in rows]
    compile_s: dict[str, float] = {}
    warm = functools.partial(compile_kernels, campaign.plants, campaign.controllers,
                             campaign.sensors)
    if pending and client is None:
        compile_s = {"local": timed(warm)}
    elif pending:
        compile_s = warm_up(client, warm, WARMUP_PLUGIN)
    if progress is not None:  # first call: compiled, about to fly
        progress(done, total)

    def saved(i: int, batch_rows: list[dict]) -> None:
        nonlocal done
        task = pending[i]
        results.write_batch(out, task, batch_rows)
        rows[task.index] = batch_rows
        done += len(batch_rows)
        if progress is not None:
            progress(done, total)

    t0 = time.perf_counter()
    map_batches(fly_batch, pending, client=client, on_done=saved, prefix="campaign")
    wall = time.perf_counter() - t0
    all_rows = [r for i in sorted(rows) for r in rows[i]]
    files = [results.write_flights(out, all_rows)]
    summary = summarize(all_rows)
    notes = [f"Campaign file: {campaign.source}."]
    files.append(out / "summary.md")
    write_atomic(files[-1], summary_markdown(summary, campaign.name, notes))
    files.append(out / "summary.json")
    write_atomic(files[-1], json.dumps(summary, indent=1) + "\n")
    if plots:
        files += write_plots(out, all_rows, campaign.name)
    return CampaignResult(out_dir=out, flights=total, batches=len(tasks),
                          batches_resumed=resumed, wall_s=wall, compile_s=compile_s,
                          summary=summary, files=files,
                          flown=sum(len(t.flights) for t in pending))
