"""`autopilot fly MISSION`: fly a mission file offline and print tracking metrics."""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time

from autopilot.cli.options import (
    OptionError,
    add_sensors_option,
    add_sim_options,
    flight_from_args,
)
from autopilot.control import registry
from autopilot.files import atomic_open
from autopilot.flight.closed_loop import LOG_EULER, LOG_POS, LOG_ROTORS, LOG_TILT, LOG_U
from autopilot.flight.fly import FlightRecord, fly_mission
from autopilot.flight.record_metrics import flight_metrics
from sim.params import SimParams


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of `autopilot fly`."""
    p = argparse.ArgumentParser(prog="autopilot fly",
                                description="Fly a mission offline, faster than real time.")
    p.add_argument("mission", help="mission file (.yaml, .plan or QGC WPL 110)")
    add_sim_options(p)
    add_sensors_option(p, "ideal")
    p.add_argument("--max-time-s", type=float, default=None,
                   help="simulated time limit (default: generous, from the mission)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="write paper-style plots")
    p.add_argument("--csv", metavar="FILE", help="write the time series")
    return p


def result_dict(rec: FlightRecord, mission_name: str, controller: str, plant: str,
                wall_s: float, params: SimParams | None = None) -> dict:
    """The JSON object `--json` prints: the names, ``flight_metrics``, the fence breaches
    ([{"t_s", "text"}], empty without any) and the wall time."""
    params = params or SimParams()
    return {"mission": mission_name, "controller": controller, "plant": plant,
            **flight_metrics(rec, params.limits, params.control_dt_s),
            "fence_breaches": [{"t_s": t, "text": text} for t, text in rec.fence_breaches],
            "wall_time_s": wall_s}


def write_csv(path: str, rec: FlightRecord) -> None:
    """Time series: time, position, reference, attitude, U1..U4, rotor speeds, tilt."""
    cols = (["t_s", "north_m", "east_m", "down_m", "ref_north_m", "ref_east_m",
             "ref_down_m", "roll_rad", "pitch_rad", "yaw_rad", "u1_n", "u2_nm", "u3_nm",
             "u4_nm", "rotor1_rad_s", "rotor2_rad_s", "rotor3_rad_s", "tilt_rad"])
    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for i in range(len(rec.t_s)):
            row = rec.log[i]
            w.writerow([f"{rec.t_s[i]:.4f}", *(f"{v:.6g}" for v in row[LOG_POS:LOG_POS + 3]),
                        *(f"{v:.6g}" for v in rec.ref[i, 0:3]),
                        *(f"{v:.6g}" for v in row[LOG_EULER:LOG_EULER + 3]),
                        *(f"{v:.6g}" for v in row[LOG_U:LOG_U + 4]),
                        *(f"{v:.6g}" for v in row[LOG_ROTORS:LOG_ROTORS + 3]),
                        f"{row[LOG_TILT]:.6g}"])


def main(argv: list[str] | None = None) -> int:
    """Run `autopilot fly`; returns the exit code (0 completed, 1 not completed, 2 error)."""
    from autopilot.mission.file_error import MissionFileError
    from autopilot.mission.interchange import load_any_mission

    args = build_parser().parse_args(argv)
    try:
        mission = load_any_mission(args.mission)
        flight = flight_from_args(args)
    except (MissionFileError, OptionError) as exc:
        print(f"autopilot fly: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rec = fly_mission(mission, flight, max_time_s=args.max_time_s)
    wall = time.perf_counter() - t0
    out = result_dict(rec, mission.name, args.controller, args.plant, wall,
                      flight.params)
    if args.csv:
        write_csv(args.csv, rec)
    if args.plot:
        from autopilot.plots import plot_flight

        plot_flight(args.plot, rec.t_s, rec.log[:, LOG_POS:LOG_POS + 3], rec.ref[:, 0:3],
                    rec.log[:, LOG_EULER:LOG_EULER + 3],
                    f"{mission.name}: {registry.spec(args.controller).label} on the "
                    f"{args.plant} plant")
    if args.json:
        print(json.dumps(out))
    else:
        _print_table(out)
    return 0 if rec.completed else 1


def _print_table(out: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{out['mission']} ({out['controller']}, {out['plant']} plant, "
                        f"{out['sensors']} sensors)")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_row("completed", "yes" if out["completed"] else f"no ({out['stop_reason']})")
    table.add_row("items reached", str(out["items_reached"]))
    table.add_row("flight time (s)", f"{out['duration_s']:.1f}")
    table.add_row("rms error (m)", f"{out['rms_error_m']:.4f}")
    table.add_row("max error (m)", f"{out['max_error_m']:.4f}")
    if out["estimate_rms_error_m"] is not None:
        table.add_row("estimate rms error (m)", f"{out['estimate_rms_error_m']:.4f}")
    table.add_row("ITAE (eq. 40)", f"{out['itae']:.2f}")
    table.add_row("control effort U2+U3+U4 (N·m/s)", f"{out['effort_tv_nm_s']:.3f}")
    table.add_row("final position NED (m)",
                  ", ".join(f"{v:.2f}" for v in out["final_pos_ned"]))
    for breach in out["fence_breaches"]:
        table.add_row("fence breach", f"{breach['text']} at {breach['t_s']:.1f} s")
    table.add_row("wall time (s)", f"{out['wall_time_s']:.3f}")
    Console().print(table)


if __name__ == "__main__":
    sys.exit(main())
