"""Throughput of the tuner: batch_itae particle-steps/s and the wall time of one PSO stage.

    .venv/bin/python benchmarks/bench_tune.py [--repeats 5] [--stage-iterations 1000]
                                              [--stage-runs 1] [--skip-stage] [--robust]
                                              [--compare-ceilings]
                                              [--compile-order {calls,pytest}]
                                              [--controllers pid,ibsm]

Stages run with fixed bounds (``max_widenings=0``), so each measures the same work.
A *particle-step* is one control period (2 ms, two RK4 plant steps) of one particle.
Prints: batch_itae on the paper plant for every registered controller, swarm 30, 10 s
step test (inner stage), median of ``--repeats``; the same on the full plant; a breakdown
per control period (plant RK4, control law, ITAE bookkeeping, thread scaling, PSO overhead); and the
wall time of one paper-configuration stage (30 particles, ``--stage-iterations``, no
patience, paper plant only; ``--robust`` adds the default full-plant robustness term;
``--compare-ceilings`` also runs it without the personal-best ceilings, which fly every
particle to the end).  Target: 60 s per stage.

``--compile-order calls|pytest`` instead flies the paper-configuration stage of every
registered controller, or of ``--controllers`` (``--robust-plant none``, swarm 30, 10 s
at 500 Hz, ``--stage-iterations``), in child processes, each on a fresh ``NUMBA_CACHE_DIR``:
"fresh" compiles for the stage alone; "after tests" first compiles the plain-Python
entries with integer plant kinds (``calls``: the integrator, ground contact, a logged
step flight, in the child; ``pytest``: ``pytest tests/test_plant.py tests/test_fly.py``
on the same cache, then the stage in a new process).  Prints flown and effective
particle-steps/s of both, their ratio (goal: within 5 %) and whether the tuned gains
are bit-identical, medians of ``--stage-runs`` alternating runs.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit

from autopilot.control import registry
from autopilot.control.gains import default_gains
from autopilot.control.layout import C_G, C_MASS, CTRL_STATE_SIZE, MEAS_SIZE
from autopilot.tuning.bounds import stage_bounds
from autopilot.tuning.pso import PsoSettings, minimise
from autopilot.tuning.step_tests import experiment_costs, make_experiment, stage_indices
from autopilot.tuning.tune import TuneSettings, tune
from sim.integrate import rk4_step_full, rk4_step_paper
from sim.layout import PLANT_FULL, PLANT_PAPER
from sim.params import SimParams

SWARM = 30


def swarm_for(ctrl: str, rng: np.random.Generator) -> np.ndarray:
    """(30, 24): hand gains with the inner-stage gains drawn log-uniformly in the bounds,
    the hand gains themselves as row 0 (a realistic first PSO iteration)."""
    base = default_gains(ctrl).as_array()
    b = stage_bounds(ctrl, "inner")
    idx = stage_indices(ctrl, "inner")
    g = np.tile(base, (SWARM, 1))
    u = rng.uniform(np.log10(b.lower), np.log10(b.upper), size=(SWARM, b.dim))
    g[1:, idx] = 10.0 ** u[1:]
    return g


def timed(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls (after one warm-up)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


@njit(cache=True)
def _plant_only(kind: int, x0: np.ndarray, u: np.ndarray, pp: np.ndarray, n: int,
                n_sub: int, dt: float) -> float:
    """n control periods of plant integration alone (held input)."""
    x = x0.copy()
    wind = np.zeros(3)
    for _ in range(n):
        for _ in range(n_sub):
            if kind == PLANT_PAPER:  # as closed_loop_step calls them
                rk4_step_paper(x, u, wind, pp, dt)
            else:
                rk4_step_full(x, u, wind, pp, dt)
    return x[2]


@njit  # not cached: it takes the law kernel as an argument
def _control_only(law, g: np.ndarray, cs: np.ndarray, ref: np.ndarray,
                  dt: float) -> float:
    """The control law alone, on a fixed hover measurement, once per reference row."""
    meas = np.zeros(MEAS_SIZE)
    meas[2] = -5.0
    cstate = np.zeros(CTRL_STATE_SIZE)
    u = np.zeros(4)
    acc = 0.0
    for i in range(ref.shape[0]):
        law(meas, ref[i], g, cs, cstate, dt, u)
        acc += u[0]
    return acc


def bench_batch(repeats: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    out = {}
    for plant in ("paper", "full"):
        for ctrl in registry.names():
            exp = make_experiment("inner", ctrl, plant)
            for label, g in (("hand x30", np.tile(default_gains(ctrl).as_array(), (SWARM, 1))),
                             ("random swarm", swarm_for(ctrl, rng))):
                t = timed(lambda g=g, exp=exp: experiment_costs(exp, g), repeats)
                rate = SWARM * exp.periods / t
                out[f"{plant} {ctrl} {label}"] = rate
                print(f"batch_itae {plant:5s} {ctrl:4s} {label:12s}: {rate / 1e6:6.2f} M "
                      f"particle-steps/s  ({t * 1e3:6.1f} ms per swarm evaluation)")
    return out


def bench_breakdown(repeats: int) -> None:
    base = registry.spec(registry.DEFAULT)
    exp = make_experiment("inner", base.name, "paper")
    n = exp.periods
    g = default_gains(base.name).as_array()
    u = np.array([exp.cs[C_MASS] * exp.cs[C_G], 0.0, 0.0, 0.0])
    t_plant = timed(lambda: _plant_only(0, exp.x0, u, exp.pp, n, exp.substeps,
                                        exp.dt_s / exp.substeps), repeats) / n
    law = registry.LAWS[base.ctrl_type]
    t_ctrl = timed(lambda: _control_only(law, g, exp.cs, exp.ref, exp.dt_s), repeats) / n
    one = g[None, :]
    numba.set_num_threads(1)
    t_loop1 = timed(lambda: experiment_costs(exp, np.tile(g, (SWARM, 1))), repeats) / (SWARM * n)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    t_loopn = timed(lambda: experiment_costs(exp, np.tile(g, (SWARM, 1))), repeats) / (SWARM * n)
    t_single = timed(lambda: experiment_costs(exp, one), repeats) / n
    print(f"\nper control period, paper plant, {base.label} (1 thread unless noted):")
    print(f"  plant only (2 RK4 steps)      {t_plant * 1e9:7.0f} ns")
    print(f"  control law only              {t_ctrl * 1e9:7.0f} ns")
    print(f"  closed loop + ITAE, 1 thread  {t_loop1 * 1e9:7.0f} ns  "
          f"(rest: measure, clamps, errors {max(0.0, t_loop1 - t_plant - t_ctrl) * 1e9:.0f} ns)")
    print(f"  closed loop + ITAE, {numba.config.NUMBA_NUM_THREADS} threads "
          f"{t_loopn * 1e9:7.0f} ns per particle-step "
          f"(scaling x{t_loop1 / t_loopn:.2f})")
    print(f"  single particle call          {t_single * 1e9:7.0f} ns (includes call overhead)")
    b = stage_bounds(base.name, "inner")
    s = PsoSettings(swarm_size=SWARM, max_iterations=200)
    t0 = time.perf_counter()
    minimise(lambda x: np.sum(np.log10(x) ** 2, axis=1), b, s, np.random.default_rng(0))
    t_pso = (time.perf_counter() - t0) / 200
    print(f"  PSO bookkeeping per iteration {t_pso * 1e3:7.3f} ms "
          f"(vs {t_loopn * SWARM * n * 1e3:.0f} ms of flying)")
    # what-if: one RK4 step per control period (plant_dt_s = control_dt_s = 2 ms)
    coarse = make_experiment("inner", base.name, "paper", SimParams(plant_dt_s=0.002))
    swarm = np.tile(g, (SWARM, 1))
    t_coarse = timed(lambda: experiment_costs(coarse, swarm), repeats) / (SWARM * n)
    c_fine = experiment_costs(exp, g[None, :])[0]
    c_coarse = experiment_costs(coarse, g[None, :])[0]
    print(f"  what-if plant_dt_s = 2 ms (1 RK4 step per period): {t_coarse * 1e9:.0f} ns per "
          f"particle-step, x{t_loopn / t_coarse:.2f}; shipped-gain ITAE changes by "
          f"{abs(c_coarse / c_fine - 1):.1e} (relative)")


def bench_stage(iterations: int, runs: int, with_robust: bool, compare: bool) -> None:
    print(f"\none stage, swarm {SWARM}, {iterations} iterations, no patience, 10 s at 500 Hz:")
    variants: tuple[tuple[str, ...], ...] = ((), ("full",)) if with_robust else ((),)
    ceilings = (True, False) if compare else (True,)
    for ctrl in registry.names():
        for robust in variants:
            for ceil in ceilings:
                walls = []
                for _ in range(runs):
                    s = TuneSettings(ctrl, stages=("inner",), robust_plants=robust,
                                     ceilings=ceil, max_widenings=0, objective="paper",
                                     pso=PsoSettings(swarm_size=SWARM,
                                                     max_iterations=iterations))
                    t0 = time.perf_counter()
                    r = tune(s, date="bench")
                    walls.append(time.perf_counter() - t0)
                wall = statistics.median(walls)
                st = r.stages[0]
                name = "paper only" if not robust else "paper + full (default)"
                name += ", ceilings" if ceil else ", no ceilings"
                print(f"  {ctrl:4s} inner, {name:34s}: {wall:6.1f} s wall "
                      f"({st.particle_steps_per_s / 1e6:.2f} M particle-steps/s flown, "
                      f"{st.effective_particle_steps_per_s / 1e6:.2f} M effective, "
                      f"{100 * st.pruned_fraction:.0f} % cut short; ITAE "
                      f"{st.cost_before:.4g} -> {st.cost_after:.4g}); "
                      f"{wall / 60.0:.2f}x the 60 s target")


ROOT = Path(__file__).resolve().parent.parent


def prime_plain_calls() -> None:
    """Compile the plain-Python entries with integer plant kinds, as the tests do."""
    from autopilot.control.gains import default_gains as hand
    from autopilot.tuning.step_tests import experiment_per_channel, fly_step
    from sim.environment import ground_contact
    from sim.integrate import rk4_step
    from sim.params import pack_plant_params

    pp = pack_plant_params(SimParams())
    for kind, n in ((PLANT_PAPER, 12), (PLANT_FULL, 17)):
        x = np.zeros(n)
        x[2] = -5.0
        if kind == PLANT_FULL:
            x[6] = 1.0
        rk4_step(int(kind), x, np.zeros(4), np.zeros(3), pp, 1e-3)
        ground_contact(int(kind), x)
    for plant in ("paper", "full"):
        exp = make_experiment("inner", registry.DEFAULT, plant)
        fly_step(exp, hand(registry.DEFAULT))
        experiment_per_channel(exp, hand(registry.DEFAULT))


def child_stage(ctrl: str, iterations: int, prime: str) -> dict[str, object]:
    """One paper-configuration stage of ``ctrl`` in this process (compiled first)."""
    if prime == "calls":
        prime_plain_calls()

    def settings(n: int) -> TuneSettings:
        return TuneSettings(ctrl, stages=("inner",), robust_plants=(), max_widenings=0,
                            objective="paper",
                            pso=PsoSettings(swarm_size=SWARM, max_iterations=n))

    tune(settings(2), date="bench")  # compile (or load) every kernel the stage uses
    r = tune(settings(iterations), date="bench")
    st = r.stages[0]
    return {"flown": st.particle_steps_per_s, "effective": st.effective_particle_steps_per_s,
            "pruned": st.pruned_fraction, "wall_s": st.wall_s,
            "gains": [float(v).hex() for v in r.gains.as_array()],
            "cost": float(st.cost_after).hex()}


def _run_child(ctrl: str, iterations: int, prime: str) -> dict[str, object]:
    """``child_stage`` in a new process on a fresh numba cache, after ``prime``."""
    with tempfile.TemporaryDirectory(prefix="bench_tune_nb_") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        if prime == "pytest":
            subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                            "tests/test_plant.py", "tests/test_fly.py"],
                           cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)
        out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child-stage",
                              ctrl, "--stage-iterations", str(iterations), "--prime",
                              "calls" if prime == "calls" else "none"],
                             cwd=ROOT, env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_compile_order(iterations: int, runs: int, prime: str,
                        controllers: list[str]) -> None:
    """Fresh cache against plain-Python entries compiled first, per controller."""
    after = "after tests" if prime == "pytest" else "after plain calls"
    print(f"\npaper-configuration stage (robust-plant none, swarm {SWARM}, {iterations} "
          f"iterations, 10 s at 500 Hz), fresh cache vs {after} ({prime}); "
          f"medians of {runs}, M particle-steps/s:")
    for ctrl in controllers:
        fresh: list[dict[str, object]] = []
        primed: list[dict[str, object]] = []
        for _ in range(runs):
            fresh.append(_run_child(ctrl, iterations, "none"))
            primed.append(_run_child(ctrl, iterations, prime))

        def med(rs: list[dict[str, object]], key: str) -> float:
            return statistics.median(float(r[key]) for r in rs)  # type: ignore[arg-type]

        same = all(r["gains"] == fresh[0]["gains"] for r in fresh + primed)
        print(f"  {ctrl:4s} fresh: {med(fresh, 'flown') / 1e6:5.2f} flown, "
              f"{med(fresh, 'effective') / 1e6:5.2f} effective; {after}: "
              f"{med(primed, 'flown') / 1e6:5.2f} flown, "
              f"{med(primed, 'effective') / 1e6:5.2f} effective; ratio "
              f"{med(primed, 'effective') / med(fresh, 'effective'):.3f} "
              f"({100 * med(fresh, 'pruned'):.0f} % cut short); tuned gains "
              f"{'bit-identical' if same else 'DIFFER'}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--stage-iterations", type=int, default=1000)
    p.add_argument("--stage-runs", type=int, default=1)
    p.add_argument("--skip-stage", action="store_true")
    p.add_argument("--robust", action="store_true",
                   help="also time the stage with the default full-plant robustness term")
    p.add_argument("--compare-ceilings", action="store_true",
                   help="also time each stage without the personal-best ceilings")
    p.add_argument("--compile-order", choices=("calls", "pytest"),
                   help="only the fresh-cache vs compiled-first stage comparison")
    p.add_argument("--controllers", default=",".join(registry.names()),
                   help="with --compile-order: comma-separated (default every registered)")
    p.add_argument("--child-stage", help=argparse.SUPPRESS)
    p.add_argument("--prime", default="none", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.child_stage:
        print(json.dumps(child_stage(a.child_stage, a.stage_iterations, a.prime)))
        return
    if a.compile_order:
        print(f"numba: {numba.config.NUMBA_NUM_THREADS} threads; load average "
              f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
        bench_compile_order(a.stage_iterations, a.stage_runs, a.compile_order,
                            [c for c in a.controllers.split(",") if c])
        return
    bench_batch(a.repeats)
    print(f"numba: {numba.config.NUMBA_NUM_THREADS} threads, {numba.threading_layer()} layer")
    bench_breakdown(a.repeats)
    if not a.skip_stage:
        bench_stage(a.stage_iterations, a.stage_runs, a.robust, a.compare_ceilings)


if __name__ == "__main__":
    main()
