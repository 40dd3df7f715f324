"""One campaign flight, flown as `autopilot fly` flies it, and a batch of them (a task).

``fly_one`` builds the Flight exactly as ``cli.options.flight_from_args`` does
(``flight.conditions.flight_in_conditions``: the conditions and the gusts from
``default_rng(seed)``), flies ``flight.fly.fly_mission`` and takes the metrics from
``flight.record_metrics.flight_metrics``, so a campaign row and `autopilot fly --json`
agree.  Each flight's randomness comes from its own seed, so a row does not depend on
which worker flew it or what it flew before.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from autopilot.campaign.grid import FlightSpec
from autopilot.control import registry
from autopilot.control.gains import Gains
from autopilot.flight.conditions import flight_in_conditions, with_conditions
from autopilot.flight.flight import Flight
from autopilot.flight.fly import fly_mission
from autopilot.flight.record_metrics import flight_metrics
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.model import Mission
from sim.layout import PLANT_NAMES
from sim.params import SimParams
from sim.sensor_params import sensing_params

METRICS = ("completed", "stop_reason", "duration_s", "rms_error_m", "max_error_m", "itae",
           "saturated_s", "effort_tv_nm_s", "items_reached", "estimate_rms_error_m",
           "wall_s")
"""Metric columns of a flight row (after the FlightSpec fields and ``mission_name``)."""


@dataclass(frozen=True)
class BatchTask:
    """What a worker needs to fly one batch: the flights and the parsed inputs."""

    index: int
    flights: tuple[FlightSpec, ...]
    missions: dict[str, Mission]
    gains: dict[str, Gains] = field(default_factory=dict)
    params: SimParams = field(default_factory=SimParams)
    max_time_s: float | None = None


def fly_one(spec: FlightSpec, mission: Mission, gains: dict[str, Gains],
            params: SimParams, max_time_s: float | None) -> dict:
    """Fly one flight; its row: the FlightSpec fields, the mission's name, the metrics."""
    t0 = time.perf_counter()
    flight = flight_in_conditions(spec.plant, spec.controller, gains, params, spec.seed,
                                  spec.wind_m_s, spec.wind_dir_deg, spec.mass_scale,
                                  spec.inertia_scale,
                                  sensing_params(spec.sensors))
    rec = fly_mission(mission, flight, max_time_s=max_time_s)
    m = flight_metrics(rec, flight.params.limits, flight.params.control_dt_s)
    wall = time.perf_counter() - t0
    row = {**asdict(spec), "mission_name": mission.name}
    row.update({k: m[k] for k in METRICS if k != "wall_s"})
    row["wall_s"] = wall
    return row


def fly_batch(task: BatchTask) -> list[dict]:
    """Fly a batch's flights in order; their rows."""
    return [fly_one(f, task.missions[f.mission], task.gains, task.params, task.max_time_s)
            for f in task.flights]


def compile_kernels(plants: tuple[str, ...] = tuple(PLANT_NAMES),
                    controllers: tuple[str, ...] = registry.names(),
                    sensings: tuple[str, ...] = ("ideal",)) -> None:
    """Fly a fraction of a second on each of ``plants``, ``controllers`` and ``sensings``
    (a campaign's axes; default every plant and controller, ideal), in a gusty wind, so
    every kernel a campaign flight runs is compiled (or loaded from numba's cache)."""
    mission = Mission("warm-up", (Takeoff(1.0),))
    params = with_conditions(SimParams(), 1.0, 0.0)
    for plant in plants:
        for controller in controllers:
            for sensors in map(sensing_params, sensings):
                flight = Flight(plant=plant, controller=controller, params=params,
                                rng=np.random.default_rng(0), sensors=sensors)
                fly_mission(mission, flight, max_time_s=0.05)
