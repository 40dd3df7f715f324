"""A tuning stage's cost: the experiments it flies, added up, for the PSO.

The ``paper`` objective is the stage's step test (``tuning.step_tests``) on the tuning
plant plus, for each robustness plant, the same test there and the ``combined`` test
(every step at once, outer loop on, all six channels).  The ``robust`` objective adds
the disturbance cases of ``tuning.disturbances`` (flights in wind, position ITAE) to both
stages.  Every experiment is an eq. 40 ITAE flown by the swarm kernel; the stage
cost is their sum, each already weighted by its ``weights``.
"""

from __future__ import annotations

import functools

import numpy as np

from autopilot.control.gains import ControlSettings, Gains
from autopilot.tuning.disturbances import disturbance_experiment, disturbances_for
from autopilot.tuning.step_tests import (
    COMBINED,
    StepExperiment,
    StepSettings,
    expand,
    experiment_costs_flown,
    make_experiment,
    stage_indices,
)
from sim.params import SimParams
from sim.sensor_params import SensorParams

# A row pruned in a later experiment must be *robustly* above its ceiling, whatever the
# rounding of the sum over experiments: prune a relative 1e-12 late.
CEILING_MARGIN = 1.0 + 1e-12


def sub_vector_cost(sub: np.ndarray, ceiling: np.ndarray | None = None, *,
                    exps: tuple[StepExperiment, ...], base: np.ndarray, index: np.ndarray,
                    threads: int | None, count_periods: bool = False
                    ) -> np.ndarray | tuple[np.ndarray, int]:
    """Top-level chunk cost (picklable through functools.partial): sum over ``exps``.

    With ``ceiling`` (k,), a row whose running sum exceeds its ceiling stops being flown
    (the rest of that experiment and the later ones) and gets a cost above the ceiling;
    rows that stay below get exactly the cost they would get without one.  Returns the
    costs, or (costs, control periods flown) with ``count_periods``.
    """
    if threads is not None:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    full = expand(sub, base, index)
    k = full.shape[0]
    ceil = np.full(k, np.inf) if ceiling is None else np.asarray(ceiling, dtype=float)
    total = np.zeros(k)
    flown = 0
    for exp in exps:
        live = np.flatnonzero(total <= ceil)
        if live.size == 0:
            break
        costs, n = experiment_costs_flown(exp, full[live],
                                          (ceil[live] - total[live]) * CEILING_MARGIN)
        total[live] += costs
        flown += n
    return (total, flown) if count_periods else total


def stage_experiments(stage: str, controller: str, plant: str = "paper",
                      params: SimParams | None = None, steps: StepSettings | None = None,
                      control: ControlSettings | None = None,
                      robust_plants: tuple[str, ...] = (), objective: str = "paper",
                      sensors: SensorParams | None = None, sensing: str = "ideal",
                      sensor_seed: int = 0) -> tuple[StepExperiment, ...]:
    """Every experiment a stage's cost flies, in the order they are flown: the step
    test on ``plant``; per robustness plant the same test there (if it differs) and
    the ``COMBINED`` test; then the objective's disturbance cases for the stage.  With
    ``sensors`` every one is flown on estimates (named ``sensing``; noise drawn from
    ``sensor_seed``)."""
    how = {"sensors": sensors, "sensing": sensing, "sensor_seed": sensor_seed}
    exps = (make_experiment(stage, controller, plant, params, steps, control, **how),)
    for p in dict.fromkeys(robust_plants):
        if p != plant:
            exps += (make_experiment(stage, controller, p, params, steps, control, **how),)
        exps += (make_experiment(COMBINED, controller, p, params, steps, control, **how),)
    for case in disturbances_for(objective, stage):
        exps += (disturbance_experiment(case, controller, params, steps, control, **how),)
    return exps


def stage_cost_fn(stage: str, controller: str, base: Gains, plant: str = "paper",
                  params: SimParams | None = None, steps: StepSettings | None = None,
                  control: ControlSettings | None = None, threads: int | None = None,
                  robust_plants: tuple[str, ...] = (), count_periods: bool = False,
                  objective: str = "paper", sensors: SensorParams | None = None,
                  sensing: str = "ideal", sensor_seed: int = 0) -> functools.partial:
    """Batch cost for PSO: (k, d) searched sub-vectors -> (k,) costs.

    ``d`` is the stage's channels times the controller's terms (inner: 4 channels, outer:
    2), in ``stage_indices`` order; the other gains stay as in ``base``.  The cost is the
    sum of ``stage_experiments``' ITAEs: the robustness plant's tests make gains fly the
    other model in a whole manoeuvre (on the full plant a climb that cuts U1 to zero
    leaves the rotors no torque), the disturbance cases make them hold against wind.  The
    result is a ``functools.partial`` of a top-level function, so it pickles for
    ``--workers``; its ``exps`` keyword holds the experiments.  ``threads`` caps numba's
    threads in the process that evaluates it (use 1 in worker processes).  It takes an
    optional second argument, per-row cost ceilings (``sub_vector_cost``), and with
    ``count_periods`` returns (costs, control periods flown).
    """
    if base.controller != controller:
        raise ValueError(f"base gains are {base.controller}, not {controller}")
    exps = stage_experiments(stage, controller, plant, params, steps, control,
                             robust_plants, objective, sensors, sensing, sensor_seed)
    return functools.partial(sub_vector_cost, exps=exps, base=base.as_array(),
                             index=stage_indices(controller, stage), threads=threads,
                             count_periods=count_periods)
