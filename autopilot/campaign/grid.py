"""A campaign's flights: the grid expanded, each flight's wind direction, the batches.

The grid is the product mission x controller x plant x sensors x wind x mass x inertia x
seed, in
that order (the order of the file's lists); a flight's number ``flight`` is its place in
it, the key results are sorted by.  Paired seeds: every controller, plant and condition
flies the same seeds, and a seed's wind direction (uniform on [0, 360) deg unless the
file gives ``wind_dir_deg``) depends on the seed alone, drawn from its own generator
(``SeedSequence(seed, spawn_key=(DIRECTION_STREAM,))``), apart from the gust stream
the flight draws from ``default_rng(seed)`` as `autopilot fly --seed` does.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from autopilot.campaign.spec import Campaign
from autopilot.mission.flight_time import default_time_limit
from autopilot.mission.model import Mission

DIRECTION_STREAM = 0x57D1
"""Spawn key of the wind-direction generator, apart from the flight's own stream."""

TASK_S = 0.5
"""Aimed wall time of one task (s): long against Dask's ~1 ms per task, short enough to
balance the workers and lose little when one dies."""

WALL_PER_SIM_S = {"paper": 1.0e-3, "full": 1.1e-3}
"""Rough wall seconds per simulated second per plant (measured on this 2-core machine,
unloaded), only to size the batches; fixed so the same file always gives the same
batches."""

WALL_PER_FLIGHT_S = 0.02
"""Rough fixed wall seconds of a flight (setting up, the metrics), likewise."""


@dataclass(frozen=True)
class FlightSpec:
    """One flight of a campaign: its number in the grid and its conditions."""

    flight: int
    mission: str
    controller: str
    plant: str
    sensors: str
    wind_m_s: float
    wind_dir_deg: float
    mass_scale: float
    inertia_scale: float
    seed: int


def wind_direction_deg(seed: int) -> float:
    """The seed's wind direction, uniform on [0, 360) deg, a function of the seed only."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(DIRECTION_STREAM,)))
    return float(rng.uniform(0.0, 360.0))


def expand(campaign: Campaign) -> list[FlightSpec]:
    """Every flight of the campaign, numbered in grid order."""
    directions = {s: (campaign.wind_dir_deg if campaign.wind_dir_deg is not None
                      else wind_direction_deg(s)) for s in campaign.seeds}
    grid = itertools.product(campaign.missions, campaign.controllers, campaign.plants,
                             campaign.sensors, campaign.wind_m_s, campaign.mass_scale,
                             campaign.inertia_scale, campaign.seeds)
    return [FlightSpec(i, m, c, p, se, w, directions[s], ms, js, s)
            for i, (m, c, p, se, w, ms, js, s) in enumerate(grid)]


def nominal_time_s(mission: Mission, max_time_s: float | None) -> float:
    """The simulated time a flight of ``mission`` is expected to take (s)."""
    nominal = (default_time_limit(mission) - 60.0) / 3.0
    return nominal if max_time_s is None else min(nominal, max_time_s)


def batches(campaign: Campaign, flights: list[FlightSpec],
            task_s: float = TASK_S) -> list[list[FlightSpec]]:
    """Consecutive runs of flights whose estimated wall time reaches ``task_s`` each.

    Deterministic (estimates only, no measurement): the same campaign gives the same
    batches, which is what ``--resume`` relies on.
    """
    out: list[list[FlightSpec]] = []
    current: list[FlightSpec] = []
    est = 0.0
    cost = {m: nominal_time_s(mission, campaign.max_time_s)
            for m, mission in campaign.missions.items()}
    for f in flights:
        current.append(f)
        est += WALL_PER_FLIGHT_S + cost[f.mission] * WALL_PER_SIM_S.get(
            f.plant, max(WALL_PER_SIM_S.values()))
        if est >= task_s:
            out.append(current)
            current, est = [], 0.0
    if current:
        out.append(current)
    return out

