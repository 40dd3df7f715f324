"""Command-line options shared by the vehicle, `fly`, `tune` and `step-response`."""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping

import numpy as np

from autopilot.control import registry
from autopilot.control.gains import Gains, GainsFileError, load_gains_file
from autopilot.flight.conditions import with_conditions
from autopilot.flight.flight import Flight
from sim.params import SimParams, load_sim_params
from sim.sensor_file import load_sensor_params
from sim.sensor_params import SENSINGS, SensorParams, sensing_params


class OptionError(ValueError):
    """A bad command-line value; the CLI prints it and exits 2."""


def add_sim_options(parser: argparse.ArgumentParser) -> None:
    """--controller, --plant, --gains, --sim-params, --wind-m-s, --wind-dir-deg, --seed."""
    parser.add_argument("--controller", default=registry.DEFAULT,
                        help=f"{registry.choices_text()} (default {registry.DEFAULT})")
    parser.add_argument("--plant", default="paper", help="paper or full (default paper)")
    parser.add_argument("--gains", metavar="FILE", help="gains YAML (a section per "
                        f"controller: {', '.join(n + ':' for n in registry.names())})")
    parser.add_argument("--sim-params", metavar="FILE", help="vehicle/environment YAML")
    parser.add_argument("--wind-m-s", type=float, default=0.0,
                        help="mean wind speed, m/s, with gusts of 30%% of it")
    parser.add_argument("--wind-dir-deg", type=float, default=0.0,
                        help="direction the wind blows from, deg (0 = north)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (gusts)")


def add_sensors_option(parser: argparse.ArgumentParser, default: str) -> None:
    """--sensors ideal|realistic|FILE with the command's own default."""
    parser.add_argument("--sensors", default=default, metavar="ideal|realistic|FILE",
                        help="what the controllers fly on: ideal (the true state), "
                             "realistic (IMU, GPS, barometer and compass models and the "
                             "EKF, the defaults of docs/sensing.md) or a sensors file "
                             f"(YAML, those keys); default {default}")


def sensing_name(args: argparse.Namespace) -> str:
    """What --sensors names: "ideal", "realistic" or the sensors file as given."""
    return getattr(args, "sensors", "ideal") or "ideal"


def sensors_from_args(args: argparse.Namespace) -> SensorParams | None:
    """None for --sensors ideal, else the sensors (OptionError for a bad file)."""
    choice = sensing_name(args)
    if choice in SENSINGS:
        return sensing_params(choice)
    try:
        return load_sensor_params(choice)
    except FileNotFoundError:
        raise OptionError(f"--sensors: {choice} not found (ideal, realistic or a sensors "
                          "file)") from None
    except (OSError, ValueError) as exc:
        raise OptionError(f"--sensors: {exc}") from None


def sim_params_from_args(args: argparse.Namespace) -> SimParams:
    """SimParams from --sim-params and --wind-m-s."""
    params = SimParams()
    if getattr(args, "sim_params", None):
        try:
            params = load_sim_params(args.sim_params)
        except (OSError, ValueError) as exc:
            raise OptionError(str(exc)) from None
    wind = getattr(args, "wind_m_s", 0.0) or 0.0
    if not math.isfinite(wind) or wind < 0:
        raise OptionError(f"--wind-m-s must be a finite speed >= 0, got {wind}")
    try:
        return with_conditions(params, wind, getattr(args, "wind_dir_deg", 0.0))
    except ValueError as exc:
        raise OptionError(f"--wind-dir-deg: {exc}") from None


def flight_from_args(args: argparse.Namespace, gains: Mapping[str, Gains] | None = None
                     ) -> Flight:
    """A Flight built from the shared options; OptionError for bad values.

    ``gains``: every controller's gains, already loaded (a fleet loads them once, not
    once per vehicle); else ``--gains`` and the shipped files are read.
    """
    try:
        registry.spec(args.controller)
    except ValueError as exc:
        raise OptionError(str(exc)) from None
    if args.plant not in ("paper", "full"):
        raise OptionError(f"unknown plant '{args.plant}' (choose paper or full)")
    sensors = sensors_from_args(args)
    if gains is not None:
        return Flight(plant=args.plant, controller=args.controller,
                      params=sim_params_from_args(args), gains=dict(gains),
                      rng=np.random.default_rng(getattr(args, "seed", 0)), sensors=sensors)
    gains = {}
    if getattr(args, "gains", None):
        try:
            gains = load_gains_file(args.gains)
        except GainsFileError as exc:
            raise OptionError(str(exc)) from None
    return Flight(plant=args.plant, controller=args.controller,
                  params=sim_params_from_args(args), gains=gains,
                  rng=np.random.default_rng(getattr(args, "seed", 0)), sensors=sensors)
