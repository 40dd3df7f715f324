"""Compile (or load from numba's disk cache) the closed-loop entries ahead of need.

Each (plant, controller) combination has four entries: ``run``, the closed loop that
``Flight.advance`` (so `fly`, the vehicle and campaigns) calls, and ``batch``, the swarm
ITAE kernel of the tuner and the step tests (``closed_loop``), each on the true state;
``sensed`` and ``sensed_batch``, the same two flown on estimates (``sensed_loop``,
``sensed_swarm``: realistic sensing).  Each takes 10-60 s to compile on an empty cache
and milliseconds to load from a warm one; this module calls each once with a few
control periods, so the next process (or the next call here) only loads it.

    python -m autopilot.flight.warmup [--reverse] [--plant P] [--kind K ...]
                                      [--skip P:C:K] [--only P:C:K] [--nice N]

compiles all 24 (or those of one plant and/or the kinds named, or just the ``--only``
ones, less the ``--skip``ped ones),
printing the seconds each took and whether it was compiled or loaded from the cache
(``entry_line``, which the vehicle prints too); ``--reverse`` goes from the last
combination to the first (the test suite starts one so while it works from the first);
``--nice`` lowers its priority (the vehicle's background warm-up uses it).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.control import registry
from autopilot.control.layout import REF_SIZE
from autopilot.flight import closed_loop
from autopilot.flight.closed_loop import batch_itae
from autopilot.flight.flight import Flight
from autopilot.flight.sensed_loop import sensed_run_entry
from autopilot.flight.sensed_swarm import batch_sensed_itae, sensed_batch_entry, sensed_start
from sim.layout import PLANT_NAMES
from sim.sensor_params import SensorParams

KINDS = ("run", "batch", "sensed", "sensed_batch")
SENSED_KINDS = {"run": "sensed", "batch": "sensed_batch"}
"""The entry a kind flies with realistic sensing."""


def entries() -> Iterator[tuple[str, str, str]]:
    """Every (plant, controller, kind), plants and controllers in registry order."""
    for plant in PLANT_NAMES:
        for controller in registry.names():
            for kind in KINDS:
                yield plant, controller, kind


def compile_entry(plant: str, controller: str, kind: str) -> float:
    """Call one entry with a few control periods of hover; the seconds it took
    (compile or cache load, and the negligible flight)."""
    if kind not in KINDS:
        raise ValueError(f"unknown entry kind '{kind}' ({' or '.join(KINDS)})")
    t0 = time.perf_counter()
    sensors = SensorParams() if kind in ("sensed", "sensed_batch") else None
    flight = Flight(plant=plant, controller=controller, rng=np.random.default_rng(0),
                    sensors=sensors)
    ref = np.zeros((4, REF_SIZE))
    if kind in ("run", "sensed"):
        flight.advance(ref)
    elif kind == "sensed_batch":
        assert sensors is not None
        start = sensed_start(sensors, "realistic", 0, flight.plant_kind, flight.x,
                             flight.dt_s, ref.shape[0])
        batch_sensed_itae(flight.plant_kind, registry.spec(controller).ctrl_type,
                          flight.x.copy(), flight.pp, flight.gains[controller].as_array()[None, :],
                          flight.cs, ref, np.zeros((1, 3)), flight.dt_s, flight.substeps,
                          np.ones(6), 1e6, np.array([np.inf]), np.zeros(1, dtype=np.int64),
                          start)
    else:
        gains = flight.gains[controller].as_array()[None, :]
        batch_itae(flight.plant_kind, registry.spec(controller).ctrl_type, flight.x.copy(),
                   flight.pp, gains, flight.cs, ref, np.zeros((1, 3)), flight.dt_s,
                   flight.substeps,
                   np.ones(6), 1e6, np.array([np.inf]), np.zeros(1, dtype=np.int64))
    return time.perf_counter() - t0


def _dispatcher(plant: str, controller: str, kind: str) -> Any:
    kind_no, ctrl = PLANT_NAMES[plant], registry.spec(controller).ctrl_type
    if kind == "sensed":
        return sensed_run_entry(kind_no, ctrl)
    if kind == "sensed_batch":
        return sensed_batch_entry(kind_no, ctrl)
    return closed_loop.kernel_entries(kind_no, ctrl)[KINDS.index(kind)]


def entry_loaded(plant: str, controller: str, kind: str) -> bool:
    """True if this process loaded the entry from the disk cache (False: it compiled it,
    or has not called it yet)."""
    return sum(_dispatcher(plant, controller, kind).stats.cache_hits.values()) > 0


def entry_cached(plant: str, controller: str, kind: str) -> bool:
    """True if the disk cache has an index for the entry (numba's ``NAME-LINE.pyXY.nbi``
    in the dispatcher's cache folder): a call will most likely load, not compile."""
    dispatcher = _dispatcher(plant, controller, kind)
    folder = Path(dispatcher.stats.cache_path)
    return any(folder.glob(f"*{dispatcher.py_func.__qualname__}-*.nbi"))


def entry_line(plant: str, controller: str, kind: str, seconds: float) -> str:
    """One line about one entry: ``run   paper pid    14.2 s compiled``."""
    how = "loaded" if entry_loaded(plant, controller, kind) else "compiled"
    return f"{kind:5s} {plant:5s} {controller:5s} {seconds:6.1f} s {how}"


def parse_entry(text: str) -> tuple[str, str, str]:
    """``PLANT:CONTROLLER:KIND`` as a tuple; ValueError if any part is unknown."""
    parts = tuple(text.split(":"))
    if (len(parts) != 3 or parts[0] not in PLANT_NAMES or parts[1] not in registry.names()
            or parts[2] not in KINDS):
        raise ValueError(f"want PLANT:CONTROLLER:KIND ({'/'.join(PLANT_NAMES)}, "
                         f"{'/'.join(registry.names())}, {'/'.join(KINDS)}), got {text!r}")
    return parts  # type: ignore[return-value]


def main(argv: list[str] | None = None) -> int:
    """Compile the chosen entries, one line per entry on stdout."""
    p = argparse.ArgumentParser(prog="python -m autopilot.flight.warmup",
                                description="Compile the closed-loop kernels into the cache.")
    p.add_argument("--reverse", action="store_true", help="last combination first")
    p.add_argument("--plant", choices=tuple(PLANT_NAMES), help="only this plant's entries")
    p.add_argument("--kind", choices=KINDS, action="append", default=None,
                   help="only entries of this kind (repeatable)")
    p.add_argument("--skip", action="append", default=[], metavar="PLANT:CONTROLLER:KIND",
                   help="leave this entry out (repeatable)")
    p.add_argument("--only", action="append", default=[], metavar="PLANT:CONTROLLER:KIND",
                   help="just this entry (repeatable)")
    p.add_argument("--nice", type=int, default=0, help="lower the priority by N first")
    args = p.parse_args(argv)
    try:
        skip = {parse_entry(s) for s in args.skip}
        only = {parse_entry(s) for s in args.only}
    except ValueError as exc:
        p.error(str(exc))
    if args.nice > 0:
        os.nice(args.nice)
    order = [e for e in entries() if e not in skip and args.plant in (None, e[0])
             and (args.kind is None or e[2] in args.kind) and (not only or e in only)]
    if args.reverse:
        order.reverse()
    total = 0.0
    for plant, controller, kind in order:
        s = compile_entry(plant, controller, kind)
        total += s
        print(entry_line(plant, controller, kind, s), flush=True)
    print(f"all {len(order)} entries: {total:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
