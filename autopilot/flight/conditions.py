"""The flight conditions a flight is flown in: wind, mass and inertia on top of SimParams.

One implementation for ``autopilot fly`` (``cli.options.sim_params_from_args``), the
campaigns (``autopilot.campaign``) and the tuner's acceptance flights, so each is set up
exactly as `fly` does (``flight_in_conditions``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from autopilot.control.gains import Gains
from autopilot.flight.flight import Flight
from sim.environment import wind_from_speed
from sim.params import SimParams
from sim.sensor_params import SensorParams


def with_conditions(params: SimParams, wind_m_s: float = 0.0, wind_dir_deg: float = 0.0,
                    mass_scale: float | None = None,
                    inertia_scale: float | None = None) -> SimParams:
    """``params`` in a mean wind of ``wind_m_s`` (m/s, gusts 30 % of it) blowing from
    ``wind_dir_deg`` (deg, 0 = north), with the mass and inertia scaled if given.

    Wind 0 keeps the params' own environment (as `autopilot fly` without --wind-m-s);
    a wind keeps its drag and scale factors.  ValueError for a negative or non-finite
    wind or a scale that is not a finite number > 0.
    """
    if not math.isfinite(wind_m_s) or wind_m_s < 0:
        raise ValueError(f"wind must be a finite speed >= 0 m/s, got {wind_m_s}")
    if not math.isfinite(wind_dir_deg):
        raise ValueError(f"wind direction must be finite, got {wind_dir_deg}")
    env = params.environment
    if wind_m_s > 0:
        env = replace(wind_from_speed(wind_m_s, wind_dir_deg),
                      drag_n_per_m_s=env.drag_n_per_m_s, mass_scale=env.mass_scale,
                      inertia_scale=env.inertia_scale)
    for name, value in (("mass_scale", mass_scale), ("inertia_scale", inertia_scale)):
        if value is None:
            continue
        if not math.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be a finite number > 0, got {value}")
        env = replace(env, **{name: float(value)})
    if env is params.environment:
        return params
    return replace(params, environment=env)


def flight_in_conditions(plant: str, controller: str, gains: Mapping[str, Gains],
                         params: SimParams, seed: int, wind_m_s: float = 0.0,
                         wind_dir_deg: float = 0.0, mass_scale: float | None = None,
                         inertia_scale: float | None = None,
                         sensors: SensorParams | None = None) -> Flight:
    """A Flight as `autopilot fly` builds one: ``with_conditions(params, ...)`` and the
    gusts drawn from ``numpy.random.default_rng(seed)``; ``gains`` replaces the shipped
    gains of the controllers it names; ``sensors`` None flies on the true state, else on
    the filter's estimate from these sensors (as `fly --sensors`).  Campaign flights and
    the tuner's acceptance flights are built here, so they fly what `fly` flies."""
    p = with_conditions(params, wind_m_s, wind_dir_deg, mass_scale, inertia_scale)
    return Flight(plant=plant, controller=controller, params=p, gains=dict(gains),
                  rng=np.random.default_rng(seed), sensors=sensors)
