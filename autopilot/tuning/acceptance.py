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

These are the project's own acceptance bars for shipped gains (``tests/test_control.py``
checks the shipped gains against them independently).
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.control.gains import Gains
from autopilot.control.layout import REF_SIZE
from autopilot.flight.closed_loop import LOG_EULER, LOG_POS
from autopilot.flight.flight import Flight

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


def acceptance_failures(gains: Gains) -> list[str]:
    """Every acceptance manoeuvre the gains fail, on both plants ([] if they pass)."""
    out = []
    for plant in PLANTS:
        out += step_failures(gains, plant) + large_step_failures(gains, plant)
    return out
