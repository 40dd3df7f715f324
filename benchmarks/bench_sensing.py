"""What realistic sensing costs: `autopilot fly` on the full plant, ideal against
realistic (sensors, the filter, the output predictor), in one run.

Prints, per controller, the real-time factor (simulated seconds per wall second) of a
whole `fly` of the square (the CLI in this process, kernels already compiled: a first
flight is flown and dropped), ideal and realistic, medians of ``--runs``, and their
ratio; the closed loop alone (control periods per second, 60 s hover and step); and the
tuner's swarm kernel on the outer step test of the full plant (particle-steps per
second, a swarm of ``--swarm`` on all numba threads; ``closed_loop.batch_itae`` against
``sensed_swarm.batch_sensed_itae``).  Target: realistic `fly` >= 100x real time.

    python benchmarks/bench_sensing.py [--runs 5] [--controllers pid,ibsm,se3] [--swarm 30]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import statistics
import time

import numpy as np

from autopilot.cli import fly as fly_cli
from autopilot.control import registry
from autopilot.control.layout import REF_SIZE
from autopilot.flight.flight import Flight
from autopilot.tuning.step_tests import experiment_costs_flown, make_experiment
from sim.sensor_params import SensorParams


def fly_rtf(controller: str, sensors: str) -> float:
    """Simulated s per wall s of one `autopilot fly missions/square.yaml --plant full`."""
    out = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out):
        fly_cli.main(["missions/square.yaml", "--plant", "full", "--controller", controller,
                      "--sensors", sensors, "--json"])
    wall = time.perf_counter() - t0
    return json.loads(out.getvalue())["duration_s"] / wall


def loop_rate(controller: str, sensors: SensorParams | None, seconds: float = 60.0) -> float:
    """Control periods per wall second of the closed loop alone (no log)."""
    f = Flight(plant="full", controller=controller, sensors=sensors,
               rng=np.random.default_rng(0))
    n = int(round(seconds / f.dt_s))
    ref = np.zeros((n, REF_SIZE))
    ref[:, 0], ref[:, 2] = 1.0, -5.0
    f.place(0.0, 0.0, 5.0, 0.0)
    t0 = time.perf_counter()
    f.advance(ref, log=False)
    return n / (time.perf_counter() - t0)


def swarm_rate(controller: str, sensors: SensorParams | None, swarm: int) -> float:
    """Particle-steps per wall second of the swarm kernel on the full plant's outer step
    test (10 s), every particle flown to the end (no ceiling)."""
    exp = make_experiment("outer", controller, "full", sensors=sensors)
    g = Flight(plant="full", controller=controller).gains[controller].as_array()
    gains = g * np.random.default_rng(0).uniform(0.8, 1.2, (swarm, g.size))
    experiment_costs_flown(exp, gains[:1])                          # compile, dropped
    t0 = time.perf_counter()
    _, flown = experiment_costs_flown(exp, gains)
    return flown / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--controllers", default=",".join(registry.names()))
    p.add_argument("--swarm", type=int, default=30)
    args = p.parse_args()
    for c in args.controllers.split(","):
        for s in ("ideal", "realistic"):
            fly_rtf(c, s)                                           # compile, dropped
        ideal, real, li, lr, si, sr = [], [], [], [], [], []
        for _ in range(args.runs):                                  # alternated
            ideal.append(fly_rtf(c, "ideal"))
            real.append(fly_rtf(c, "realistic"))
            li.append(loop_rate(c, None))
            lr.append(loop_rate(c, SensorParams()))
            si.append(swarm_rate(c, None, args.swarm))
            sr.append(swarm_rate(c, SensorParams(), args.swarm))
        mi, mr = statistics.median(ideal), statistics.median(real)
        print(f"{c:5s} fly square, full plant: ideal {mi:6.0f}x, realistic {mr:6.0f}x real "
              f"time (ratio {mr / mi:.2f}); closed loop: ideal {statistics.median(li):,.0f}, "
              f"realistic {statistics.median(lr):,.0f} periods/s; swarm of {args.swarm}: "
              f"ideal {statistics.median(si):,.0f}, realistic {statistics.median(sr):,.0f} "
              f"particle-steps/s (medians of {args.runs})")


if __name__ == "__main__":
    main()
