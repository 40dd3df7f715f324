"""The two tuning stages' step experiments as data, and the PSO batch cost over them.

Stage ``inner`` (tuned first): outer loop off, the vehicle starts hovering at
``hover_alt_m`` (paper plant: state zero but z; full plant: ``hover_trim``) and gets
simultaneous steps in altitude, commanded roll, commanded pitch and yaw, held for
``duration_s`` at the control rate.  ITAE weights 1 on z, roll, pitch, yaw.
Stage ``outer``: outer loop on, same start, steps of ``xy_step_m`` in north and east,
altitude and yaw held.  ITAE weights 1 on x and y; the inner gains stay fixed.
Robustness test ``combined`` (not a stage): the x, y, altitude and yaw steps at once,
outer loop on, ITAE on all six channels; the tuner adds it, flown on the full plant.

Both stages score with ``closed_loop.batch_itae`` (eq. 40, trapezoid on the control grid),
the same closed-loop step the flight code runs; ``tuning.objective`` adds the tests up
into a stage's cost.  With sensors (``make_experiment(..., sensors=...)``) the experiment
carries a ``flight.sensed_swarm.SensedStart`` and is flown on estimates
(``sensed_swarm.batch_sensed_itae``, the sensed loop of the flights), scored on the truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from autopilot.control import registry
from autopilot.control.allocation import hover_trim
from autopilot.control.gains import ControlSettings, Gains, pack_control_settings
from autopilot.control.layout import (
    CHANNELS,
    CTRL_STATE_SIZE,
    R_PITCH,
    R_ROLL,
    R_YAW,
    REF_SIZE,
)
from autopilot.flight.closed_loop import (
    LOG_EULER,
    LOG_PITCH_CMD,
    LOG_POS,
    LOG_ROLL_CMD,
    LOG_SIZE,
    STOP_NONE,
    batch_itae,
    itae_run,
    run_closed_loop,
)
from autopilot.flight.sensed_loop import run_sensed_loop
from autopilot.flight.sensed_swarm import SensedStart, batch_sensed_itae, sensed_start
from sim.layout import PLANT_FULL, PLANT_NAMES, STATE_SIZE
from sim.params import SimParams, pack_plant_params
from sim.sensor_params import SensorParams

STAGES = ("inner", "outer")
STAGE_CHANNELS = {"inner": ("z", "roll", "pitch", "yaw"), "outer": ("x", "y")}
# Not a tuning stage: every step at once with the outer loop on, ITAE on all six channels.
COMBINED = "combined"
SCORED_CHANNELS = {**STAGE_CHANNELS, COMBINED: CHANNELS}


@dataclass(frozen=True)
class StepSettings:
    """Step sizes and length of the tuning experiments (SI units).

    Defaults: hover at 5 m; inner stage +1 m altitude, 0.1 rad roll and pitch, 0.2 rad
    yaw; outer stage 1 m north and 1 m east; 10 s (Table 1's simulation time); a run
    that diverges or produces a non-finite command costs ``penalty``.
    """

    hover_alt_m: float = 5.0
    alt_step_m: float = 1.0
    roll_step_rad: float = 0.1
    pitch_step_rad: float = 0.1
    yaw_step_rad: float = 0.2
    x_step_m: float = 1.0
    y_step_m: float = 1.0
    duration_s: float = 10.0
    penalty: float = 1.0e6

    def __post_init__(self) -> None:
        for name in ("hover_alt_m", "duration_s", "penalty"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        for name in ("alt_step_m", "roll_step_rad", "pitch_step_rad", "yaw_step_rad",
                     "x_step_m", "y_step_m"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite")


@dataclass(frozen=True)
class StepExperiment:
    """Everything one experiment's kernel call needs; picklable (plain ints, floats,
    arrays).  ``wind`` (n, 3) m/s NED per control period, or (1, 3) held: still air for
    the step tests, a wind series for the disturbance cases (``tuning.disturbances``).
    ``sensing``: None flies on the true state, else on estimates from that start."""

    stage: str
    controller: str
    plant: str
    plant_kind: int
    ctrl_kind: int
    x0: np.ndarray
    pp: np.ndarray
    cs: np.ndarray
    ref: np.ndarray
    dt_s: float
    substeps: int
    weights: np.ndarray
    penalty: float
    wind: np.ndarray = field(default_factory=lambda: np.zeros((1, 3)))
    sensing: SensedStart | None = None

    @property
    def sensing_name(self) -> str:
        """"ideal", or the sensing's name ("realistic" or a sensors file)."""
        return "ideal" if self.sensing is None else self.sensing.sensing

    @property
    def periods(self) -> int:
        """Control periods flown per gain vector."""
        return int(self.ref.shape[0])

    @property
    def t_s(self) -> np.ndarray:
        """Time of each logged sample after the start (s): dt, 2 dt, ..., n dt."""
        return self.dt_s * np.arange(1, self.periods + 1)


def start_state(plant: str, params: SimParams, alt_m: float) -> np.ndarray:
    """Hover at ``alt_m`` above the origin, level, yaw 0 (full plant: its hover trim)."""
    kind = PLANT_NAMES[plant]
    x = np.zeros(STATE_SIZE[kind])
    if kind == PLANT_FULL:
        x, _ = hover_trim(pack_control_settings(params, ControlSettings(), plant), 0.0)
    x[2] = -alt_m
    return x


def step_reference(stage: str, steps: StepSettings, n: int) -> np.ndarray:
    """(n, REF_SIZE) held reference rows of ``stage``: position NED, yaw, roll/pitch cmd."""
    ref = np.zeros((n, REF_SIZE))
    if stage == COMBINED:
        ref[:, 0] = steps.x_step_m
        ref[:, 1] = steps.y_step_m
        ref[:, 2] = -(steps.hover_alt_m + steps.alt_step_m)
        ref[:, R_YAW] = steps.yaw_step_rad
    elif stage == "inner":
        ref[:, 2] = -(steps.hover_alt_m + steps.alt_step_m)
        ref[:, R_ROLL] = steps.roll_step_rad
        ref[:, R_PITCH] = steps.pitch_step_rad
        ref[:, R_YAW] = steps.yaw_step_rad
    else:
        ref[:, 0] = steps.x_step_m
        ref[:, 1] = steps.y_step_m
        ref[:, 2] = -steps.hover_alt_m
    return ref


def make_experiment(stage: str, controller: str, plant: str = "paper",
                    params: SimParams | None = None, steps: StepSettings | None = None,
                    control: ControlSettings | None = None,
                    sensors: SensorParams | None = None, sensing: str = "realistic",
                    sensor_seed: int = 0) -> StepExperiment:
    """Build one stage's step experiment; ``control.outer_loop`` is set by the stage.

    ``stage`` may also be ``COMBINED``: x, y, altitude and yaw steps at once, outer loop on,
    all six channels scored (the robustness test).  ``sensors``: fly on estimates from
    these sensors (named ``sensing`` in reports), their noise drawn from ``sensor_seed``.
    """
    if stage not in SCORED_CHANNELS:
        raise ValueError(f"unknown stage '{stage}' (inner or outer)")
    ctrl_kind = registry.spec(controller).ctrl_type
    if plant not in PLANT_NAMES:
        raise ValueError(f"unknown plant '{plant}' (paper or full)")
    params = params or SimParams()
    steps = steps or StepSettings()
    control = replace(control or ControlSettings(), outer_loop=stage != "inner")
    n = max(1, int(round(steps.duration_s / params.control_dt_s)))
    weights = np.array([1.0 if ch in SCORED_CHANNELS[stage] else 0.0 for ch in CHANNELS])
    x0 = start_state(plant, params, steps.hover_alt_m)
    return StepExperiment(
        stage=stage, controller=controller, plant=plant, plant_kind=PLANT_NAMES[plant],
        ctrl_kind=ctrl_kind, x0=x0,
        pp=pack_plant_params(params), cs=pack_control_settings(params, control, plant),
        ref=step_reference(stage, steps, n), dt_s=params.control_dt_s,
        substeps=params.substeps, weights=weights, penalty=steps.penalty,
        sensing=experiment_sensing(sensors, sensing, sensor_seed, plant, x0,
                                   params.control_dt_s, n))


def experiment_sensing(sensors: SensorParams | None, sensing: str, seed: int, plant: str,
                       x0: np.ndarray, dt_s: float, periods: int) -> SensedStart | None:
    """None without sensors, else the sensed start of an experiment from ``x0``."""
    if sensors is None:
        return None
    return sensed_start(sensors, sensing, seed, PLANT_NAMES[plant], x0, dt_s, periods)


def stage_indices(controller: str, stage: str) -> np.ndarray:
    """Positions in the flat 24-vector (``Gains.as_array``) of the stage's searched gains."""
    n = len(registry.spec(controller).terms)
    return np.array([CHANNELS.index(ch) * n + t for ch in STAGE_CHANNELS[stage]
                     for t in range(n)], dtype=np.int64)


def expand(sub: np.ndarray, base: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Full (k, 24) gain vectors: ``base`` with columns ``index`` replaced by ``sub``."""
    sub = np.atleast_2d(np.asarray(sub, dtype=float))
    full = np.tile(np.asarray(base, dtype=float), (sub.shape[0], 1))
    full[:, index] = sub
    return full


def experiment_costs(exp: StepExperiment, gains: np.ndarray,
                     ceiling: np.ndarray | None = None) -> np.ndarray:
    """Weighted eq. 40 cost of each full (k, 24) gain vector on ``exp``.

    ``ceiling`` (k,): a row stops once its cost is known to exceed its ceiling and gets
    that partial cost (``closed_loop.itae_run``); None flies every row to the end.
    """
    return experiment_costs_flown(exp, gains, ceiling)[0]


def experiment_costs_flown(exp: StepExperiment, gains: np.ndarray,
                           ceiling: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """``experiment_costs`` and the control periods actually flown over all rows."""
    g = np.ascontiguousarray(np.atleast_2d(gains), dtype=float)
    k = g.shape[0]
    ceil = np.full(k, np.inf) if ceiling is None else np.ascontiguousarray(ceiling, float)
    if ceil.shape != (k,):
        raise ValueError(f"ceiling must have shape ({k},), got {ceil.shape}")
    flown = np.zeros(k, dtype=np.int64)
    if exp.sensing is not None:
        costs = batch_sensed_itae(exp.plant_kind, exp.ctrl_kind, exp.x0, exp.pp, g, exp.cs,
                                  exp.ref, exp.wind, exp.dt_s, exp.substeps, exp.weights,
                                  exp.penalty, ceil, flown, exp.sensing)
        return costs, int(flown.sum())
    costs = batch_itae(exp.plant_kind, exp.ctrl_kind, exp.x0, exp.pp, g, exp.cs, exp.ref,
                       exp.wind, exp.dt_s, exp.substeps, exp.weights, exp.penalty, ceil,
                       flown)
    return costs, int(flown.sum())


def experiment_per_channel(exp: StepExperiment, gains: Gains) -> tuple[float, np.ndarray]:
    """(weighted cost, unweighted per-channel ITAE (6,)) of one gain set on ``exp``."""
    if exp.sensing is not None:
        per2 = np.zeros((1, 6))
        costs = batch_sensed_itae(exp.plant_kind, exp.ctrl_kind, exp.x0, exp.pp,
                                  gains.as_array()[None, :], exp.cs, exp.ref, exp.wind,
                                  exp.dt_s, exp.substeps, exp.weights, exp.penalty,
                                  np.array([np.inf]), np.zeros(1, dtype=np.int64),
                                  exp.sensing, per2)
        return float(costs[0]), per2[0]
    per = np.zeros(6)
    cost, _ = itae_run(exp.plant_kind, exp.ctrl_kind, exp.x0, exp.pp, gains.as_array(),
                       exp.cs, exp.ref, exp.wind, exp.dt_s, exp.substeps, exp.weights,
                       exp.penalty, np.inf, per)
    return float(cost), per


def fly_step(exp: StepExperiment, gains: Gains) -> tuple[np.ndarray, np.ndarray]:
    """Fly one gain set through ``exp`` with a log: (t_s (n,), log (n, LOG_SIZE)).

    Row i is the state after control period i, at t = (i + 1) * dt (``closed_loop``'s log
    columns: pos, vel, euler, U, rotors, tilt, commanded roll/pitch, ground flag).  A run
    that diverges stops early, so n may be shorter than ``exp.periods``.
    """
    x = exp.x0.copy()
    cstate = np.zeros(CTRL_STATE_SIZE)
    log = np.zeros((exp.periods, LOG_SIZE))
    status = np.zeros(3, dtype=np.int64)
    if exp.sensing is not None:
        start = exp.sensing.copy()
        run_sensed_loop(exp.plant_kind, exp.ctrl_kind, x, cstate, exp.pp, gains.as_array(),
                        exp.cs, exp.ref, exp.wind, exp.dt_s, exp.substeps, log, STOP_NONE,
                        np.zeros(2), status, start, start.normals, np.zeros((0, 10)))
    else:
        run_closed_loop(exp.plant_kind, exp.ctrl_kind, x, cstate, exp.pp, gains.as_array(),
                        exp.cs, exp.ref, exp.wind, exp.dt_s, exp.substeps, log,
                        STOP_NONE, np.zeros(2), status)
    n = int(status[0])
    return exp.t_s[:n], log[:n]


def step_errors(exp: StepExperiment, log: np.ndarray) -> np.ndarray:
    """Absolute errors (n, 6) of a ``fly_step`` log, as the ITAE kernel measures them.

    x, y, z (m) against the reference; roll, pitch (rad) against the commanded angles
    (the step, or the outer loop's command); yaw (rad) wrapped to [-pi, pi).
    """
    n = log.shape[0]
    ref = exp.ref[:n]
    e = np.empty((n, 6))
    e[:, 0:3] = np.abs(ref[:, 0:3] - log[:, LOG_POS:LOG_POS + 3])
    e[:, 3] = np.abs(log[:, LOG_ROLL_CMD] - log[:, LOG_EULER])
    e[:, 4] = np.abs(log[:, LOG_PITCH_CMD] - log[:, LOG_EULER + 1])
    d = ref[:, R_YAW] - log[:, LOG_EULER + 2]
    e[:, 5] = np.abs((d + np.pi) % (2.0 * np.pi) - np.pi)
    return e
