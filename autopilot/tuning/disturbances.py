"""The disturbance cases of the robust tuning objective: flights in wind, as data.

The paper's step tests hold no disturbance, so an integral gain only adds overshoot to
them and the PSO drives every position integrator towards zero; the tuned vehicle then
leaves the wind's drag uncorrected.  The ``robust`` objective (``autopilot tune
--objective robust``, the default) adds to both stages' step-test cost the ITAE of
eq. 40 over the three position channels of these flights, each times its ``weight``.
Both stages: the outer loop is the one a horizontal wind acts on, but it can only hold
the vehicle as well as the attitude loops under it let it (an underdamped pitch loop
makes every outer gain set overshoot), so the inner stage is scored flying them too,
with the outer gains it starts from:

- ``wind_hover``: a hover at 5 m (the full plant's still-air trim) hit at t = 0 by a
  mean wind of 6 m/s from a direction drawn from ``numpy.random.default_rng(seed)``
  (uniform over 0-360 deg), with Gauss-Markov gusts of 30 % of it (``sim.environment``),
  the reference held; 10 s.
- ``wind_leg``: the square's first leg (Table 3: 5 m north at 5 m altitude, the smooth
  1 m/s profile a mission flies) in a steady 6 m/s cross-wind from the east; 10 s.

Both fly the full plant in the tuner's swarm kernel (``closed_loop.batch_itae``) with
the outer loop on, scored from t = 0 as the step tests are.  The wind series of a case
depends only on its seed, so the objective is deterministic.  ``DISTURBANCE_WEIGHT``
is 1: each case counts as one more ITAE term, as the robustness plant's tests do.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from autopilot.control import registry
from autopilot.control.gains import ControlSettings, pack_control_settings
from autopilot.control.layout import CHANNELS, REF_SIZE
from autopilot.flight.reference import LineSegment
from autopilot.tuning.step_tests import (
    StepExperiment,
    StepSettings,
    experiment_sensing,
    start_state,
)
from sim.environment import wind_from_speed, wind_series
from sim.layout import PLANT_NAMES
from sim.params import SimParams, pack_plant_params
from sim.sensor_params import SensorParams

OBJECTIVES = ("paper", "robust")
"""``paper``: the step tests only (eq. 40 as the paper); ``robust``: plus the cases below."""

DISTURBANCE_WEIGHT = 1.0
"""Weight of each disturbance case's position ITAE in a stage's cost."""

POSITION_CHANNELS = ("x", "y", "z")


@dataclass(frozen=True)
class Disturbance:
    """One disturbance case: a flight in wind, scored by its position ITAE.

    ``kind`` "hover" (hold the start) or "leg" (fly ``leg_m`` north at ``speed_m_s``);
    ``wind_m_s`` mean speed; ``dir_deg`` where it blows from (None: drawn from the
    seed); ``gust_fraction`` the gusts' standard deviation over the mean (0: steady).
    """

    name: str
    kind: str
    wind_m_s: float
    dir_deg: float | None
    gust_fraction: float
    seed: int
    duration_s: float = 10.0
    weight: float = DISTURBANCE_WEIGHT
    plant: str = "full"
    leg_m: float = 5.0
    speed_m_s: float = 1.0

    def direction_deg(self) -> float:
        """Where the wind blows from (deg, 0 = north): fixed, or drawn from the seed."""
        if self.dir_deg is not None:
            return float(self.dir_deg)
        return float(np.random.default_rng(self.seed).uniform(0.0, 360.0))

    def header(self) -> dict:
        """Plain-typed description for the gains file's ``tuning:`` header."""
        d = asdict(self)
        d["dir_deg"] = round(self.direction_deg(), 3)
        if self.kind == "hover":
            del d["leg_m"], d["speed_m_s"]
        return d


ROBUST_CASES = (
    Disturbance("wind_hover", "hover", 6.0, None, 0.3, seed=0),
    Disturbance("wind_leg", "leg", 6.0, 90.0, 0.0, seed=0),
)
"""The disturbance cases of the ``robust`` objective (module docstring)."""


def disturbances_for(objective: str, stage: str) -> tuple[Disturbance, ...]:
    """The cases a stage of ``objective`` flies: ``ROBUST_CASES`` in either stage of the
    robust objective, none in the paper's.  ValueError for an unknown objective or
    stage."""
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective '{objective}' (paper or robust)")
    if stage not in ("inner", "outer"):
        raise ValueError(f"unknown stage '{stage}' (inner or outer)")
    return ROBUST_CASES if objective == "robust" else ()


def disturbance_experiment(case: Disturbance, controller: str,
                           params: SimParams | None = None,
                           steps: StepSettings | None = None,
                           control: ControlSettings | None = None,
                           sensors: SensorParams | None = None, sensing: str = "ideal",
                           sensor_seed: int = 0) -> StepExperiment:
    """The swarm-kernel experiment of one case: hover at the step tests' start altitude,
    outer loop on, the case's wind series, weights on x, y and z; on estimates with
    ``sensors`` (``step_tests.make_experiment``)."""
    params = params or SimParams()
    steps = steps or StepSettings()
    control = replace(control or ControlSettings(), outer_loop=True)
    dt = params.control_dt_s
    n = max(1, int(round(case.duration_s / dt)))
    t = dt * np.arange(1, n + 1)
    alt = steps.hover_alt_m
    if case.kind == "hover":
        ref = np.zeros((n, REF_SIZE))
        ref[:, 2] = -alt
    elif case.kind == "leg":
        ref = LineSegment((0.0, 0.0, -alt), (case.leg_m, 0.0, -alt), case.speed_m_s).sample(t)
    else:
        raise ValueError(f"unknown disturbance kind '{case.kind}' (hover or leg)")
    env = replace(wind_from_speed(case.wind_m_s, case.direction_deg(), case.gust_fraction),
                  drag_n_per_m_s=params.environment.drag_n_per_m_s)
    wind, _ = wind_series(n, dt, env, np.random.default_rng(case.seed))
    weights = np.array([case.weight if ch in POSITION_CHANNELS else 0.0 for ch in CHANNELS])
    x0 = start_state(case.plant, params, alt)
    return StepExperiment(
        stage=case.name, controller=controller, plant=case.plant,
        plant_kind=PLANT_NAMES[case.plant], ctrl_kind=registry.spec(controller).ctrl_type,
        x0=x0, pp=pack_plant_params(params),
        cs=pack_control_settings(params, control, case.plant), ref=ref,
        dt_s=dt, substeps=params.substeps, weights=weights, penalty=steps.penalty,
        wind=np.ascontiguousarray(wind),
        sensing=experiment_sensing(sensors, sensing, sensor_seed, case.plant, x0, dt, n))
