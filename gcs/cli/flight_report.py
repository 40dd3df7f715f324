"""What `gcs fly` reports of a flown mission, for one vehicle or each of a fleet: the
result object (``--json``: the keys of `autopilot fly --json`), its lines on the
terminal, and the paper-style plots of the flown track.
"""

from __future__ import annotations

import math
from pathlib import Path

from gcs.cli.session import CliError
from gcs.files.flight_log import FlightTrack, flight_metrics


def result_dict(track: FlightTrack, mission: str, controller: str, completed: bool,
                reason: str, reached: int, tlog: Path) -> dict:
    """The JSON object of `gcs fly --json` (the keys of `autopilot fly --json`)."""
    part = track.armed_part()
    m = flight_metrics(track)
    final = part.pos_ned[-1].tolist() if len(part.t_s) else [0.0, 0.0, 0.0]
    duration = float(part.t_s[-1] - part.t_s[0]) if len(part.t_s) > 1 else 0.0
    return {"mission": mission, "controller": controller, "completed": bool(completed),
            "stop_reason": reason, "duration_s": duration,
            "rms_error_m": m["rms_error_m"], "max_error_m": m["max_error_m"],
            "itae": m["itae"], "itae_channels": ["x", "y", "z", "yaw"],
            "final_pos_ned": [float(v) for v in final], "items_reached": reached,
            "tlog": str(tlog)}


def print_result(out: dict) -> None:
    """``result_dict``'s object as a few lines on stdout."""
    def f(v: float, fmt: str) -> str:
        return "nan" if v is None or math.isnan(v) else format(v, fmt)

    status = "completed" if out["completed"] else f"NOT completed ({out['stop_reason']})"
    print(f"{out['mission']} ({out['controller']}): {status}")
    print(f"  flight time {f(out['duration_s'], '.1f')} s, rms error "
          f"{f(out['rms_error_m'], '.4f')} m, max error {f(out['max_error_m'], '.4f')} m, "
          f"ITAE {f(out['itae'], '.2f')}")
    print("  final position NED " + ", ".join(f"{v:.2f}" for v in out["final_pos_ned"]))
    print(f"  telemetry log {out['tlog']}")


def plot_track(path: str | Path, track: FlightTrack, title: str) -> None:
    """Paper-style plots (autopilot.plots) of a flown track."""
    from autopilot.plots import plot_flight

    part = track.armed_part()
    try:
        plot_flight(path, part.t_s - (part.t_s[0] if len(part.t_s) else 0.0), part.pos_ned,
                    part.ref_ned, part.euler_rad, title)
    except OSError as exc:
        raise CliError(f"cannot write {path}: {exc.strerror or exc}") from None
