"""Compile (or load from numba's disk cache) the closed-loop entries ahead of need.

Each (plant, controller) combination has two entries (``closed_loop._make_entries``):
``run``, the closed loop that ``Flight.advance`` (so `fly`, the vehicle and campaigns)
calls, and ``batch``, the swarm ITAE kernel of the tuner and the step tests.  Each takes
10-20 s to compile on an empty cache and milliseconds to load from a warm one; this
module calls each once with a few control periods, so the next process (or the next
call here) only loads it.

    python -m autopilot.flight.warmup [--reverse]

compiles all twelve, printing the seconds each took; ``--reverse`` goes from the last
combination to the first (the test suite starts one so while it works from the first).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterator

import numpy as np

from autopilot.control import registry
from autopilot.control.layout import REF_SIZE
from autopilot.flight.closed_loop import batch_itae
from autopilot.flight.flight import Flight
from sim.layout import PLANT_NAMES

KINDS = ("run", "batch")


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
    flight = Flight(plant=plant, controller=controller, rng=np.random.default_rng(0))
    ref = np.zeros((4, REF_SIZE))
    if kind == "run":
        flight.advance(ref)
    else:
        gains = flight.gains[controller].as_array()[None, :]
        batch_itae(flight.plant_kind, registry.spec(controller).ctrl_type, flight.x.copy(),
                   flight.pp, gains, flight.cs, ref, flight.dt_s, flight.substeps,
                   np.ones(6), 1e6, np.array([np.inf]), np.zeros(1, dtype=np.int64))
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    """Compile every entry, one line per entry on stdout."""
    p = argparse.ArgumentParser(prog="python -m autopilot.flight.warmup",
                                description="Compile the closed-loop kernels into the cache.")
    p.add_argument("--reverse", action="store_true", help="last combination first")
    args = p.parse_args(argv)
    order = list(entries())
    if args.reverse:
        order.reverse()
    total = 0.0
    for plant, controller, kind in order:
        s = compile_entry(plant, controller, kind)
        total += s
        print(f"{kind:5s} {plant:5s} {controller:5s} {s:6.1f} s", flush=True)
    print(f"all {len(order)} entries: {total:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
