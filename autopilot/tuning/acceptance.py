"""The manoeuvres tuned gains must fly before they are kept: ITAE alone accepts too much.

The step tests' ITAE weights an error by its time, so an early overshoot costs little,
and the tests hold no large step.  Gains that score best can therefore overshoot a 1 m
step by most of a metre or sag toward the ground on a 28 m guided step.  Before a seed
study keeps a seed's gains (``seed_study``), they fly, on both plants, from a 5 m hover:

- the settle step: 1 m north, 1 m up and 0.3 rad of yaw at once; overshoot below
  ``STEP_OVERSHOOT_MAX_M`` and, from 10 s on, within 5 cm (and 0.02 rad) of the target;
- three guided-style large steps (10 m north; 7 m south-west-ish with a climb to 8 m and
  3 rad of yaw; 28 m diagonal down to 2 m with -2.5 rad): tilt under 36 deg, within 10 cm
  of the target after 30 s, and never below 40 % of the target altitude.

They then fly what users fly, in wind (``wind_failures``): the square and the
figure-eight (``missions/square.yaml`` and ``missions/figure_eight_pid.yaml``, the
faster of the paper's two eights) on both plants, in a mean wind of 6 and 8 m/s from the
north with gusts of 30 % (``autopilot fly --wind-m-s W --seed S`` for gust seeds 0, 1
and 2): every flight at 8 m/s must complete, and every flight at 6 m/s must complete
within ``WIND_RMS_MAX_M`` of rms tracking error.

These are the project's own acceptance bars for shipped gains (``tests/test_control.py``
and ``tests/test_shipped_gains.py`` check the shipped gains against them independently).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from autopilot.control.gains import Gains
from autopilot.control.layout import REF_SIZE
from autopilot.flight.closed_loop import LOG_EULER, LOG_POS
from autopilot.flight.conditions import flight_in_conditions
from autopilot.flight.flight import Flight
from autopilot.flight.fly import fly_mission
from autopilot.flight.record_metrics import flight_metrics
from autopilot.mission.model import Mission
from autopilot.mission.yaml_file import load_mission
from sim.params import SimParams

PLANTS = ("paper", "full")
START_ALT_M = 5.0
STEP_TARGET = (1.0, 0.0, 6.0, 0.3)            # north m, east m, altitude m, yaw rad
STEP_OVERSHOOT_MAX_M = 0.5
STEP_SETTLE_S, STEP_FLIGHT_S = 10.0, 15.0
SETTLE_POS_M, SETTLE_YAW_RAD = 0.05, 0.02
LARGE_TARGETS = ((10.0, 0.0, 5.0, 0.0), (-7.0, 7.0, 8.0, 3.0), (20.0, -20.0, 2.0, -2.5))
LARGE_FLIGHT_S = 30.0
TILT_MAX_RAD = math.radians(36.0)
ARRIVE_M = 0.10
SAG_FRACTION = 0.4
WIND_MISSIONS = ("square", "figure_eight_pid")
WIND_SEEDS = (0, 1, 2)
WIND_COMPLETE_M_S = 8.0
WIND_RMS_M_S = 6.0
WIND_RMS_MAX_M = 0.15
DEFAULT_MISSIONS_DIR = Path("missions")


def _hold(gains: Gains, plant: str, target: tuple[float, float, float, float],
          seconds: float) -> tuple[np.ndarray, float]:
    """Log (n, LOG_SIZE) of a hold of ``target`` from a 5 m hover, and the control period."""
    f = Flight(plant=plant, controller=gains.controller, gains={gains.controller: gains})
    f.place(0.0, 0.0, START_ALT_M, 0.0)
    north, east, alt, yaw = target
    ref = np.zeros((int(round(seconds / f.dt_s)), REF_SIZE))
    ref[:, 0], ref[:, 1], ref[:, 2], ref[:, 9] = north, east, -alt, yaw
    return f.advance(ref).log, f.dt_s


def step_failures(gains: Gains, plant: str) -> list[str]:
    """Why the settle step fails on ``plant`` ([] if it passes)."""
    log, dt = _hold(gains, plant, STEP_TARGET, STEP_FLIGHT_S)
    north, _, alt, yaw = STEP_TARGET
    out = []
    overshoot = float(log[:, LOG_POS].max() - north)
    if not overshoot < STEP_OVERSHOOT_MAX_M:
        out.append(f"{plant}: the 1 m step overshoots {overshoot:.2f} m "
                   f"(at most {STEP_OVERSHOOT_MAX_M:g})")
    tail = log[int(STEP_SETTLE_S / dt):]
    err = max(float(np.abs(tail[:, LOG_POS] - north).max()),
              float(np.abs(tail[:, LOG_POS + 2] + alt).max()))
    yaw_err = float(np.abs(tail[:, LOG_EULER + 2] - yaw).max())
    if not (err < SETTLE_POS_M and yaw_err < SETTLE_YAW_RAD):
        out.append(f"{plant}: the 1 m step is not settled after {STEP_SETTLE_S:g} s "
                   f"({err:.3f} m, {yaw_err:.3f} rad off)")
    return out


def large_step_failures(gains: Gains, plant: str) -> list[str]:
    """Why a large step fails on ``plant`` ([] if all pass)."""
    out = []
    for target in LARGE_TARGETS:
        log, _ = _hold(gains, plant, target, LARGE_FLIGHT_S)
        north, east, alt, _ = target
        name = f"{plant}: the step to ({north:g}, {east:g}, {alt:g} m)"
        tilt = float(np.abs(log[:, LOG_EULER:LOG_EULER + 2]).max())
        if not tilt < TILT_MAX_RAD:
            out.append(f"{name} tilts {math.degrees(tilt):.0f} deg")
        miss = float(np.linalg.norm(log[-1, LOG_POS:LOG_POS + 3]
                                    - np.array([north, east, -alt])))
        if not miss < ARRIVE_M:
            out.append(f"{name} ends {miss:.2f} m off")
        lowest = float(-log[:, LOG_POS + 2].max())
        if not lowest > SAG_FRACTION * alt:
            out.append(f"{name} sags to {lowest:.2f} m")
    return out


def wind_missions(folder: str | Path = DEFAULT_MISSIONS_DIR) -> dict[str, Mission]:
    """The missions the wind flights fly, from ``folder`` (the project's ``missions/``);
    FileNotFoundError naming the folder if one is missing."""
    out = {}
    for stem in WIND_MISSIONS:
        path = Path(folder) / f"{stem}.yaml"
        if not path.is_file():
            raise FileNotFoundError(f"{folder}: {path.name} not found (the paper's missions "
                                    "ship in the project's missions/ folder)")
        out[stem] = load_mission(path)
    return out


def wind_flight(gains: Gains, plant: str, mission: Mission, wind_m_s: float,
                seed: int) -> dict:
    """``flight_metrics`` of one flight of ``mission`` in a ``wind_m_s`` wind from the
    north with gust seed ``seed``, as `autopilot fly` flies it."""
    flight = flight_in_conditions(plant, gains.controller, {gains.controller: gains},
                                  SimParams(), seed, wind_m_s, 0.0)
    rec = fly_mission(mission, flight)
    return flight_metrics(rec, flight.params.limits, flight.params.control_dt_s)


def wind_failures(gains: Gains, plant: str, missions: Mapping[str, Mission]) -> list[str]:
    """Why the flights of ``missions`` (name -> mission) in wind fail on ``plant`` ([] if
    all pass; module docstring)."""
    out = []
    for stem, mission in missions.items():
        for seed in WIND_SEEDS:
            for wind in (WIND_RMS_M_S, WIND_COMPLETE_M_S):
                m = wind_flight(gains, plant, mission, wind, seed)
                name = f"{plant}: {stem} in {wind:g} m/s wind (gust seed {seed})"
                if not m["completed"]:
                    out.append(f"{name} does not complete ({m['stop_reason']})")
                elif wind == WIND_RMS_M_S and not m["rms_error_m"] <= WIND_RMS_MAX_M:
                    out.append(f"{name} tracks {m['rms_error_m']:.3f} m rms "
                               f"(at most {WIND_RMS_MAX_M:g})")
    return out


def acceptance_failures(gains: Gains, missions: Mapping[str, Mission] | None = None
                        ) -> list[str]:
    """Every acceptance manoeuvre the gains fail, on both plants ([] if they pass).
    ``missions``: the wind flights' missions, name -> mission (default
    ``wind_missions()``; empty: no flights in wind)."""
    missions = wind_missions() if missions is None else missions
    out = []
    for plant in PLANTS:
        out += step_failures(gains, plant) + large_step_failures(gains, plant)
        out += wind_failures(gains, plant, missions)
    return out
