"""Headless ground-station commands (``gcs upload|download|fly|vehicles|plot``) on one
``gcs.fleet.FleetLink`` (the app's link): ``--sysid N`` picks the vehicle, else the
first one heard. ``gcs fly FLEET.yaml`` flies a fleet file (``cmd_fly_fleet``).

Each function takes parsed arguments and returns an exit code; failures raise
``CliError`` (one line, no traceback: the CLI prints it and exits 2, or 1 for a flight
that did not complete).
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from autopilot.files import write_atomic
from autopilot.link.signing_key import SigningKeyError, load_signing_key
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.fleet_file import is_fleet_file
from autopilot.mission.flight_time import default_time_limit
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.model import Mission
from autopilot.mission.plan_file import write_plan
from autopilot.mission.wpl_file import write_wpl
from autopilot.mission.yaml_dump import dump_mission
from gcs.controller import parse_choice
from gcs.fleet import FleetLink
from gcs.flight_log import FlightTrack, flight_metrics, load_tlog_track
from gcs.link import VehicleLink
from gcs.link_transfers import PlanTransferHandle, has_fence
from gcs.mission_plan import fence_summary
from gcs.tlog import default_tlog_path

CONNECT_TIMEOUT_S = 10.0
TRANSFER_TIMEOUT_S = 30.0
COMMAND_TIMEOUT_S = 5.0
CONTROLLER_TIMEOUT_S = 30.0  # a label may take a few CTRL_TYPE sets to find
INIT_TIMEOUT_S = 180.0  # a first start compiles the flight kernels (15-30 s here)


class CliError(Exception):
    """A one-line failure; ``code`` is the exit status."""

    def __init__(self, message: str, code: int = 2) -> None:
        super().__init__(message)
        self.code = code


def load_mission_file(path: str) -> Mission:
    """YAML, .plan or QGC WPL 110; CliError naming the file, item and key."""
    try:
        return load_any_mission(path)
    except MissionFileError as exc:
        raise CliError(str(exc)) from None


def signing_key(args) -> bytes | None:  # noqa: ANN001 - argparse.Namespace
    """The key of ``--signing-key-file`` (None without it); CliError for a bad file."""
    path = getattr(args, "signing_key_file", None)
    if path is None:
        return None
    try:
        return load_signing_key(path)
    except SigningKeyError as exc:
        raise CliError(f"--signing-key-file: {exc}") from None


def open_link(url: str, tlog: str | Path | None,
              timeout_s: float = CONNECT_TIMEOUT_S, key: bytes | None = None,
              sysid: int | None = None) -> FleetLink:
    """A started link that has heard the vehicle's heartbeat (CliError otherwise): vehicle
    ``sysid``, made the active one, or the first vehicle heard.

    ``key``: the MAVLink 2 signing key (``signing_key(args)``), None for no signing.
    """
    link = _open(url, tlog, key)
    ok = (link.wait_connected(timeout_s) if sysid is None
          else link.wait_vehicles({sysid}, timeout_s))
    if not ok:
        raise _no_heartbeat(link, url, timeout_s, {sysid} if sysid is not None else None)
    if sysid is not None:
        link.select(sysid)
    link.wait_until(lambda: link.clock_estimate.measured, 2.0)  # its --speedup, for pacing
    return link


def _connect(args, tlog: str | Path | None) -> FleetLink:  # noqa: ANN001 - argparse.Namespace
    """``open_link`` with the command's options (``--sysid`` only when given)."""
    sysid = getattr(args, "sysid", None)
    extra = {} if sysid is None else {"sysid": sysid}
    return open_link(args.connect, tlog, args.connect_timeout, signing_key(args), **extra)


def _open(url: str, tlog: str | Path | None, key: bytes | None) -> FleetLink:
    try:
        link = FleetLink(url, tlog_path=tlog, signing_key=key)
    except (OSError, ValueError) as exc:
        raise CliError(f"cannot open {url}: {exc}") from None
    link.start()
    return link


def _no_heartbeat(link: FleetLink, url: str, timeout_s: float,
                  sysids: set[int] | None) -> CliError:
    """Stop ``link``; the error saying which heartbeat did not come (and hints)."""
    stats = link.link_stats
    heard = link.vehicles
    unsigned = link.unsigned_dropped
    link.stop()
    bad = stats.bad_signatures if stats is not None else 0
    hint = (f"; {bad} messages had a bad signature: is the key the vehicle's?" if bad
            else "")
    if unsigned:
        hint += (f"; ignored {unsigned} unsigned messages: is the vehicle "
                 "started with the same --signing-key-file?")
    if sysids is None:
        return CliError(f"no vehicle heartbeat on {url} within {timeout_s:g} s "
                        f"(is `autopilot` running and sending there?){hint}")
    missing = ", ".join(str(s) for s in sorted(sysids - set(heard)))
    others = ", ".join(str(s) for s in heard) or "none"
    return CliError(f"no heartbeat from vehicle sysid {missing} on {url} within "
                    f"{timeout_s:g} s (vehicles heard: {others}){hint}")


def _upload(link: VehicleLink | FleetLink, mission: Mission,
            who: str = "") -> PlanTransferHandle:
    """Upload the mission, then its fence and rally points (when it has them and the
    vehicle takes them); warnings on stderr for what the vehicle does not take. ``who``
    ('vehicle 2: ') prefixes the messages."""
    try:
        handle = link.upload_mission(mission)
    except ValueError as exc:
        raise CliError(f"{who}mission upload: {exc}") from None
    if not handle.wait(TRANSFER_TIMEOUT_S) or not handle.ok:
        raise CliError(f"{who}mission upload failed: {handle.error or 'timed out'}")
    for note in handle.notes:
        print(f"gcs: warning: {who}{note}", file=sys.stderr)
    return handle


def _must(link: VehicleLink | FleetLink, handle, what: str,  # noqa: ANN001 - a handle
          timeout_s: float = COMMAND_TIMEOUT_S) -> None:
    """Wait for a command or parameter set; CliError with the vehicle's reason if refused."""
    if not handle.wait(timeout_s):
        raise CliError(f"{what}: no answer from the vehicle")
    if not handle.accepted:
        time.sleep(0.1)  # the vehicle's STATUSTEXT saying why may trail the ACK
        why = "; ".join(link.recent_texts(1.0))
        raise CliError(handle.message + (f": {why}" if why else ""))


def cmd_upload(args) -> int:  # noqa: ANN001 - argparse.Namespace
    mission = load_mission_file(args.file)
    link = _connect(args, args.tlog)
    try:
        handle = _upload(link, mission)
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


def _wait_initialised(link: VehicleLink | FleetLink, timeout_s: float = INIT_TIMEOUT_S) -> None:
    """Wait while the vehicle heartbeats BOOT (it refuses to arm then); CliError after
    ``timeout_s`` wall seconds."""
    if not link.snapshot().initialising:
        return
    print("gcs: the vehicle is initialising (loading its flight kernels): waiting",
          file=sys.stderr, flush=True)
    if not link.wait_until(lambda: not link.snapshot().initialising, timeout_s):
        raise CliError(f"the vehicle is still initialising after {timeout_s:g} s")


class FlightWatch:
    """Watches one vehicle's flight until it has flown and is back on the ground
    disarmed, the link is lost for 5 s, a guided leg fails, or ``limit_vehicle_s`` of
    vehicle time pass. ``poll(now)`` (monotonic s): None while flying, else (landed and
    disarmed, reason)."""

    def __init__(self, link: VehicleLink | FleetLink, limit_vehicle_s: float) -> None:
        self.link = link
        self.limit_vehicle_s = limit_vehicle_s
        self.start = link.clock_estimate.now(time.monotonic()) or 0.0
        self.flew = False
        self.lost_since: float | None = None

    def poll(self, now: float) -> tuple[bool, str] | None:
        link = self.link
        snap = link.fresh_snapshot()
        self.flew |= snap.armed
        if not snap.connected:
            self.lost_since = self.lost_since or now
            return (False, "link lost") if now - self.lost_since > 5.0 else None
        self.lost_since = None
        runner = link.runner
        if runner is not None and runner.state in ("failed", "aborted"):
            return False, f"guided leg {runner.state}"
        if self.flew and not snap.armed:
            return snap.landed_state in ("ON_GROUND", "UNDEFINED"), "landed"
        vehicle_now = link.clock_estimate.now(now) or 0.0
        if vehicle_now - self.start > self.limit_vehicle_s:
            return False, "time limit"
        return None


def _wait_flight(link: VehicleLink | FleetLink, limit_vehicle_s: float) -> tuple[bool, str]:
    """Wait until the vehicle has flown and is back on the ground disarmed.

    Returns (landed and disarmed, reason). Vehicle time bounds the wait.
    """
    watch = FlightWatch(link, limit_vehicle_s)
    while True:
        time.sleep(0.02)
        done = watch.poll(time.monotonic())
        if done is not None:
            return done


def _mission_done(link: VehicleLink | FleetLink) -> bool:
    plan, snap = link.plan, link.fresh_snapshot()
    if plan is None or not plan.items:
        return False
    last = len(plan.items) - 1
    return last in snap.reached or snap.mission_seq == last


def cmd_fly(args) -> int:  # noqa: ANN001
    if is_fleet_file(args.file):
        from gcs.headless_fleet import cmd_fly_fleet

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
            _must(link, link.set_controller(args.controller), "set the controller",
                  CONTROLLER_TIMEOUT_S)
        _upload(link, mission)
        _wait_initialised(link)
        _must(link, link.fly_mission(), "fly mission (AUTO, arm)", 2 * COMMAND_TIMEOUT_S)
        landed, reason = _wait_flight(link, default_time_limit(mission))
        completed = landed and _mission_done(link)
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
        _print_result(out)
    return 0 if completed else 1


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


def _print_result(out: dict) -> None:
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
