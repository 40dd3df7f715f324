"""Headless ground-station commands (``gcs upload|download|fly|plot``) on one
``gcs.link.fleet_link.FleetLink`` (the app's link): ``--sysid N`` picks the vehicle, else
the first one heard. ``gcs fly FLEET.yaml`` flies a fleet file (``cmd_fly_fleet``).

Each function takes parsed arguments and returns an exit code; failures raise
``gcs.cli.session.CliError`` (one line, no traceback: the CLI prints it and exits 2, or
1 for a flight that did not complete). What they share with the fleet commands
(``gcs.cli.headless_fleet``) is ``gcs.cli.session`` and ``gcs.cli.flight_report``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from autopilot.files import write_atomic
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.fleet_file import is_fleet_file
from autopilot.mission.flight_time import default_time_limit
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.model import Mission
from autopilot.mission.plan_file import write_plan
from autopilot.mission.wpl_file import write_wpl
from autopilot.mission.yaml_dump import dump_mission
from gcs.cli.flight_report import plot_track, print_result, result_dict
from gcs.cli.headless_fleet import cmd_fly_fleet
from gcs.cli.session import (
    COMMAND_TIMEOUT_S,
    CONTROLLER_TIMEOUT_S,
    TRANSFER_TIMEOUT_S,
    CliError,
    mission_done,
    must_succeed,
    no_heartbeat_error,
    open_fleet_link,
    signing_key,
    upload_or_fail,
    wait_flight,
    wait_initialised,
)
from gcs.files.flight_log import flight_metrics, load_tlog_track
from gcs.files.mission_plan import fence_summary
from gcs.files.tlog import default_tlog_path
from gcs.link.fleet_link import FleetLink
from gcs.link.transfer_stages import has_fence
from gcs.protocol.controller_select import parse_choice

CONNECT_TIMEOUT_S = 10.0


def load_mission_file(path: str) -> Mission:
    """YAML, .plan or QGC WPL 110; CliError naming the file, item and key."""
    try:
        return load_any_mission(path)
    except MissionFileError as exc:
        raise CliError(str(exc)) from None


def open_link(url: str, tlog: str | Path | None,
              timeout_s: float = CONNECT_TIMEOUT_S, key: bytes | None = None,
              sysid: int | None = None) -> FleetLink:
    """A started link that has heard the vehicle's heartbeat (CliError otherwise): vehicle
    ``sysid``, made the active one, or the first vehicle heard.

    ``key``: the MAVLink 2 signing key (``signing_key(args)``), None for no signing.
    """
    link = open_fleet_link(url, tlog, key)
    ok = (link.wait_connected(timeout_s) if sysid is None
          else link.wait_vehicles({sysid}, timeout_s))
    if not ok:
        raise no_heartbeat_error(link, url, timeout_s, {sysid} if sysid is not None else None)
    if sysid is not None:
        link.select(sysid)
    link.wait_until(lambda: link.clock_estimate.measured, 2.0)  # its --speedup, for pacing
    return link


def _connect(args, tlog: str | Path | None) -> FleetLink:  # noqa: ANN001 - argparse.Namespace
    """``open_link`` with the command's options (``--sysid`` only when given)."""
    sysid = getattr(args, "sysid", None)
    extra = {} if sysid is None else {"sysid": sysid}
    return open_link(args.connect, tlog, args.connect_timeout, signing_key(args), **extra)


def cmd_upload(args) -> int:  # noqa: ANN001 - argparse.Namespace
    mission = load_mission_file(args.file)
    link = _connect(args, args.tlog)
    try:
        handle = upload_or_fail(link, mission)
    finally:
        link.stop()
    legs = sum(1 for it in mission.items if type(it).__name__ == "Lissajous")
    note = (f"; {legs} lissajous item(s) are flown by the GCS in GUIDED (`gcs fly` or the app)"
            if legs else "")
    extra = ""
    if "fence" in handle.counts:
        extra += f"; fence: {handle.counts['fence']} items ({fence_summary(mission.fence)})"
    if "rally" in handle.counts:
        extra += f"; rally: {handle.counts['rally']} points"
    print(f"uploaded {mission.name}: {handle.progress[1]} MAVLink items from "
          f"{len(mission.items)} file items{extra}{note}")
    return 0


def cmd_download(args) -> int:  # noqa: ANN001
    link = _connect(args, args.tlog)
    try:
        handle = link.download()
        if not handle.wait(TRANSFER_TIMEOUT_S) or not handle.ok:
            raise CliError(f"mission download failed: {handle.error or 'timed out'}")
    finally:
        link.stop()
    mission = handle.mission
    home = mission.home  # the vehicle's HOME_POSITION: a download without it fails
    for note in handle.notes:
        print(f"gcs: note: {note}", file=sys.stderr)
    if args.out is None:
        sys.stdout.write(dump_mission(mission))
        return 0
    out = Path(args.out)
    suffix = out.suffix.lower()
    extras = has_fence(mission) or bool(mission.rally)
    lost = ""
    try:
        if suffix in (".yaml", ".yml"):
            write_atomic(out, dump_mission(mission))
        elif suffix == ".plan":
            write_plan(out, handle.items, home, fence=mission.fence, rally=mission.rally)
        elif suffix in (".waypoints", ".txt", ".wpl"):
            write_wpl(out, handle.items, home)
            lost = "QGC WPL files hold no fence or rally points" if extras else ""
        else:
            raise CliError(f"{out}: unknown format (use .yaml, .plan or .waypoints)")
    except OSError as exc:
        raise CliError(f"cannot write {out}: {exc.strerror}") from None
    if lost:
        print(f"gcs: warning: the vehicle's fence and rally points are not in {out}: {lost}",
              file=sys.stderr)
    extra = ""
    if "fence" in handle.counts:
        extra += f", fence {handle.counts['fence']} items ({fence_summary(mission.fence)})"
    if "rally" in handle.counts:
        extra += f", rally {handle.counts['rally']} points"
    print(f"downloaded {len(handle.items)} items{extra} to {out}")
    return 0


def cmd_fly(args) -> int:  # noqa: ANN001
    if is_fleet_file(args.file):
        return cmd_fly_fleet(args)
    mission = load_mission_file(args.file)
    if args.controller is not None:
        try:
            parse_choice(args.controller)
        except ValueError as exc:
            raise CliError(str(exc)) from None
    tlog = Path(args.tlog) if args.tlog else default_tlog_path("logs")
    link = _connect(args, tlog)
    try:
        if link.state.armed:
            raise CliError("the vehicle is armed: land and disarm it first")
        if args.controller is not None:
            must_succeed(link, link.set_controller(args.controller), "set the controller",
                         CONTROLLER_TIMEOUT_S)
        upload_or_fail(link, mission)
        wait_initialised(link)
        must_succeed(link, link.fly_mission(), "fly mission (AUTO, arm)", 2 * COMMAND_TIMEOUT_S)
        landed, reason = wait_flight(link, default_time_limit(mission))
        completed = landed and mission_done(link)
        snap = link.fresh_snapshot()
        reached = len(snap.reached)
    finally:
        link.stop()
    track = load_tlog_track(tlog, snap.sysid)
    controller = snap.controller_label.lower() if snap.controller_label else snap.controller
    out = result_dict(track, mission.name, controller, completed,
                      reason if not completed else "done", reached, tlog)
    out["ctrl_type"] = snap.ctrl_type
    if args.plot:
        plot_track(args.plot, track, f"{mission.name}: {snap.controller} via the GCS")
    if args.json:
        print(json.dumps(out))
    else:
        print_result(out)
    return 0 if completed else 1


def cmd_plot(args) -> int:  # noqa: ANN001
    path = Path(args.tlog_file)
    if not path.is_file():
        raise CliError(f"{path}: no such file")
    track = load_tlog_track(path)
    if len(track.t_s) < 2:
        raise CliError(f"{path}: no LOCAL_POSITION_NED telemetry to plot")
    plot_track(args.output, track, f"{path.name}: flown track and reference")
    m = flight_metrics(track)
    print(f"wrote {args.output}: {len(track.t_s)} samples, rms error "
          f"{m['rms_error_m']:.4f} m, max error {m['max_error_m']:.4f} m")
    return 0
