"""Headless commands for several vehicles: ``gcs vehicles`` (who is on the port) and
``gcs fly FLEET.yaml`` (a fleet file: each vehicle's mission, started at its offset).

Fleet flights: every mission is checked (the fleet file loader reads them all) before
the link opens; the GCS waits for every sysid of the file, refuses armed vehicles, sets
the controller and uploads each vehicle's mission to it (one vehicle after the other),
then starts them (AUTO and arm, as single ``gcs fly``): the first at once, each other
one when its own clock has run ``start_offset_s`` seconds of vehicle (simulated) time
since the first start, so the spacing holds at any ``--speedup``. It waits until every
vehicle has landed and disarmed (or failed), then prints each vehicle's metrics, as
``gcs fly`` does for one (``--json``: one object with a ``vehicles`` list; ``--plot
F.png`` writes ``F-<sysid>.png`` per vehicle). The exit status is 0 when every vehicle
completed its mission, 1 when one did not, 2 for an error.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from autopilot.mission.file_error import MissionFileError
from autopilot.mission.fleet_file import Fleet, FleetEntry, load_fleet
from autopilot.mission.flight_time import default_time_limit
from autopilot.mission.geo import local_to_global
from autopilot.mission.model import Home
from gcs.cli.flight_report import plot_track, print_result, result_dict
from gcs.cli.session import (
    COMMAND_TIMEOUT_S,
    CONTROLLER_TIMEOUT_S,
    CliError,
    FlightWatch,
    mission_done,
    must_succeed,
    no_heartbeat_error,
    open_fleet_link,
    signing_key,
    upload_or_fail,
    wait_initialised,
)
from gcs.files.flight_log import load_tlog_track
from gcs.files.tlog import default_tlog_path
from gcs.link.interface import GroundLink
from gcs.protocol.command_client import CommandHandle
from gcs.protocol.controller_select import parse_choice
from gcs.protocol.vehicle_state import Snapshot

LISTEN_S = 3.0
"""How long (s) `gcs vehicles` listens by default."""


def vehicle_dict(snap: Snapshot) -> dict:
    """One vehicle for ``gcs vehicles --json``: id, mode, armed and position (local NED
    from its home, and lat/lon/alt above home when its home is known)."""
    out: dict = {"sysid": snap.sysid, "compid": snap.compid, "mode": snap.mode,
                 "armed": snap.armed, "landed_state": snap.landed_state,
                 "connected": snap.connected, "heartbeat_age_s": snap.heartbeat_age_s,
                 "pos_ned": list(snap.pos_ned) if snap.pos_ned is not None else None,
                 "home": list(snap.home) if snap.home is not None else None,
                 "lat_deg": None, "lon_deg": None, "alt_m": snap.altitude_m}
    if snap.home is not None and snap.pos_ned is not None:
        lat, lon = local_to_global(snap.pos_ned[0], snap.pos_ned[1], Home(*snap.home))
        out["lat_deg"], out["lon_deg"] = lat, lon
    return out


def cmd_vehicles(args) -> int:  # noqa: ANN001 - argparse.Namespace
    """List the vehicles heard within ``--listen-s`` (exit 1 if none)."""
    link = open_fleet_link(args.connect, args.tlog, signing_key(args))
    try:
        link.wait_until(lambda: False, args.listen_s)
        snaps = [k.fresh_snapshot() for k in map(link.vehicle, link.vehicles) if k is not None]
    except BaseException:
        link.stop()
        raise
    if not snaps:
        raise no_heartbeat_error(link, args.connect, args.listen_s, None)
    link.stop()
    rows = [vehicle_dict(s) for s in snaps]
    if args.json:
        print(json.dumps({"connect": args.connect, "vehicles": rows}))
        return 0
    print(f"{'sysid':>5}  {'mode':<10} {'armed':<8} {'north':>7} {'east':>7} {'alt':>6}  "
          f"{'lat':>11} {'lon':>11}  link")
    for r in rows:
        n, e, _d = r["pos_ned"] or (math.nan, math.nan, math.nan)
        alt = r["alt_m"] if r["alt_m"] is not None else math.nan
        lat = f"{r['lat_deg']:11.7f}" if r["lat_deg"] is not None else f"{'-':>11}"
        lon = f"{r['lon_deg']:11.7f}" if r["lon_deg"] is not None else f"{'-':>11}"
        age = r["heartbeat_age_s"]
        state = "lost" if not r["connected"] else f"{age:.1f} s" if age is not None else "-"
        print(f"{r['sysid']:>5}  {r['mode']:<10} {'ARMED' if r['armed'] else 'disarmed':<8} "
              f"{n:7.2f} {e:7.2f} {alt:6.2f}  {lat} {lon}  {state}")
    return 0


class _Flight:
    """One vehicle of a fleet flight: its entry, link, start handle and outcome."""

    def __init__(self, entry: FleetEntry, link: GroundLink) -> None:
        self.entry, self.link = entry, link
        self.started: CommandHandle | None = None  # the fly_mission handle
        self.started_s = 0.0  # when it was sent (monotonic s)
        self.watch: FlightWatch | None = None
        self.outcome: tuple[bool, str] | None = None  # (landed and disarmed, reason)


def load_fleet_file(path: str) -> Fleet:
    """The fleet and all its missions; CliError naming the file, entry and key."""
    try:
        return load_fleet(path)
    except MissionFileError as exc:
        raise CliError(str(exc)) from None


def cmd_fly_fleet(args) -> int:  # noqa: ANN001 - argparse.Namespace
    fleet = load_fleet_file(args.file)
    if getattr(args, "sysid", None) is not None:
        raise CliError("--sysid does not go with a fleet file (it names each vehicle)")
    if args.controller is not None:
        try:
            parse_choice(args.controller)
        except ValueError as exc:
            raise CliError(str(exc)) from None
    tlog = Path(args.tlog) if args.tlog else default_tlog_path("logs")
    link = open_fleet_link(args.connect, tlog, signing_key(args))
    try:
        if not link.wait_vehicles(set(fleet.sysids), args.connect_timeout):
            raise no_heartbeat_error(link, args.connect, args.connect_timeout, set(fleet.sysids))
        flights = [_Flight(e, link.vehicle(e.sysid)) for e in fleet.entries]  # type: ignore[arg-type]
        link.wait_until(lambda: all(f.link.clock_estimate.measured for f in flights), 2.0)
        _prepare(flights, args.controller)
        _fly(flights)
        snaps = {f.entry.sysid: f.link.fresh_snapshot() for f in flights}
        done = {f.entry.sysid: (f.outcome or (False, "not started"))[0]
                and mission_done(f.link) for f in flights}
    finally:
        link.stop()
    results = []
    for f in flights:
        sysid, snap = f.entry.sysid, snaps[f.entry.sysid]
        completed = done[sysid]
        reason = "done" if completed else (f.outcome or (False, "not started"))[1]
        controller = (snap.controller_label.lower() if snap.controller_label
                      else snap.controller)
        track = load_tlog_track(tlog, sysid)
        out = result_dict(track, f.entry.mission.name, controller, completed, reason,
                          len(snap.reached), tlog)
        if args.plot:
            plot = Path(args.plot)
            plot_track(plot.with_name(f"{plot.stem}-{sysid}{plot.suffix}"), track,
                       f"{f.entry.mission.name} (vehicle {sysid}): {snap.controller} via the GCS")
        results.append({"sysid": sysid, "start_offset_s": f.entry.start_offset_s, **out,
                        "ctrl_type": snap.ctrl_type})
    all_done = all(r["completed"] for r in results)
    if args.json:
        print(json.dumps({"fleet": fleet.name, "completed": all_done, "tlog": str(tlog),
                          "vehicles": results}))
    else:
        print(f"fleet {fleet.name}: {len(results)} vehicles, "
              f"{sum(r['completed'] for r in results)} completed")
        for r in results:
            print(f"vehicle {r['sysid']} (start +{r['start_offset_s']:g} s):")
            print_result(r)
    return 0 if all_done else 1


def _prepare(flights: list[_Flight], controller: str | None) -> None:
    """Refuse armed vehicles; set the controller and upload each vehicle's mission."""
    armed = [str(f.entry.sysid) for f in flights if f.link.state.armed]
    if armed:
        raise CliError(f"vehicle {', '.join(armed)} is armed: land and disarm first")
    for f in flights:
        who = f"vehicle {f.entry.sysid}: "
        if controller is not None:
            must_succeed(f.link, f.link.set_controller(controller),
                         f"{who}set the controller", CONTROLLER_TIMEOUT_S)
        upload_or_fail(f.link, f.entry.mission, who)
    for f in flights:
        wait_initialised(f.link)


def _fly(flights: list[_Flight]) -> None:
    """Start each vehicle at its offset (vehicle seconds on its own clock after the first
    start), then wait until every one has landed or failed."""
    t0 = time.monotonic()
    zero = {id(f): f.link.clock_estimate.now(t0) or 0.0 for f in flights}
    while any(f.outcome is None for f in flights):
        now = time.monotonic()
        for f in flights:
            if f.outcome is not None:
                continue
            if f.started is None:
                elapsed = (f.link.clock_estimate.now(now) or 0.0) - zero[id(f)]
                if elapsed >= f.entry.start_offset_s:
                    f.started, f.started_s = f.link.fly_mission(), now
                    f.watch = FlightWatch(f.link, default_time_limit(f.entry.mission))
                    print(f"gcs: vehicle {f.entry.sysid}: starting {f.entry.mission.name}",
                          file=sys.stderr, flush=True)
                continue
            handle = f.started
            if handle.done and not handle.accepted:
                f.outcome = (False, handle.message)  # 'fly mission: not started: ...'
                continue
            if not handle.done and now - f.started_s > 2 * COMMAND_TIMEOUT_S:
                f.outcome = (False, "fly mission (AUTO, arm): no answer from the vehicle")
                continue
            assert f.watch is not None
            f.outcome = f.watch.poll(now)
        time.sleep(0.02)

