"""The process `autopilot run` assembles: one vehicle or a fleet, its loop, its start-up
banner and its shutdown (``App``, ``build_app``)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from autopilot.cli.fleet import FleetLoop
from autopilot.cli.options import OptionError, flight_from_args
from autopilot.cli.realtime import RealtimeLoop
from autopilot.cli.run_endpoints import endpoints_from_args, fleet_endpoints, sdk_ports_left_out
from autopilot.cli.run_options import (
    check_fleet_options,
    check_speedup,
    parse_home,
    read_signing_key,
    worker_count,
)
from autopilot.cli.run_vehicle import VehicleApp, build_vehicle
from autopilot.control.gains import Gains
from autopilot.flight.flight import Flight
from autopilot.flight.kernel_readiness import KernelReadiness
from autopilot.link.transport import UdpLinks
from autopilot.mavlink.param_file import ParamFileError, ParamSections
from autopilot.mavlink.vehicle_protocol import VehicleProtocol
from autopilot.mission.geo import local_to_global
from autopilot.mission.model import Home
from autopilot.vehicle.vehicle import Vehicle

SAVE_RETRY_S = 1.0


@dataclass
class App:
    """The assembled process: links, vehicle, protocol, loop, start-up line(s).

    ``links``, ``vehicle`` and ``protocol`` are the first vehicle's; ``vehicles`` all of
    them (one without ``--count``); ``loop`` a ``RealtimeLoop`` for one vehicle, a
    ``FleetLoop`` for several.
    """

    links: UdpLinks
    vehicle: Vehicle
    protocol: VehicleProtocol
    loop: RealtimeLoop | FleetLoop
    banner: str
    readiness: KernelReadiness
    vehicles: list[VehicleApp] = field(default_factory=list)
    store: ParamSections | None = None
    warnings: list[str] = field(default_factory=list)
    workers: int = 1
    """Worker processes the fleet is to run on (``cli.fleet_workers``)."""

    def close(self) -> None:
        """Stop the readiness worker's children, save pending parameters, close sockets."""
        self.readiness.stop()
        if self.store is not None:
            try:
                self.store.flush()
            except (OSError, ValueError) as exc:
                print(f"autopilot: parameters not saved: {exc}", file=sys.stderr)
        for v in self.vehicles or []:
            v.links.close()
        self.links.close()


def entry_kind(flight: Flight) -> str:
    """The closed-loop entry the vehicle flies: ``sensed`` with realistic sensing."""
    return "run" if flight.sensing is None else "sensed"


def build_app(args: argparse.Namespace, argv: list[str]) -> App:
    """Everything the process runs, built from parsed options (no loop started).

    One vehicle (``--count 1``): exactly as before.  A fleet: ``check_fleet_options``
    and ``fleet_endpoints`` first (nothing opened), then vehicle by vehicle
    (``build_vehicle``); if any socket cannot be bound ("two fleets on the same ports"),
    every socket opened so far is closed and an OptionError names the vehicle and port.
    """
    check_speedup(args.speedup)
    check_fleet_options(args)
    home = parse_home(args.home)
    key = read_signing_key(args.signing_key_file) if args.signing_key_file else None
    if args.params and not Path(args.params).resolve().parent.is_dir():
        raise OptionError(f"--params: no directory for {args.params}")
    if args.count == 1:
        endpoints = endpoints_from_args(args.out, args.listen)
        flight = flight_from_args(args)
        readiness = KernelReadiness(flight.plant, flight.controller, args.background_warmup,
                                    args.kernel_compile, entry_kind(flight))
        one = build_vehicle(args, argv, flight=flight, sysid=args.sysid, home=home,
                            endpoints=endpoints, key=key, readiness=readiness)
        outs, ins = one.where()
        banner = (f"autopilot: sysid {one.sysid} tricopter ({flight.controller}, "
                  f"{flight.plant} plant, {flight.sensing_name} sensing) home "
                  f"{home.lat_deg:.6f},{home.lon_deg:.6f},{home.alt_m:g}; sending to {outs}; "
                  f"listening on "
                  f"{ins}; speedup {args.speedup:g}x"
                  f"{'; signing on' if key else ''}")
        return App(one.links, one.vehicle, one.protocol, one.loop, banner, readiness,
                   [one])
    plans = fleet_endpoints(args)
    store = None
    if args.params:
        try:
            store = ParamSections(args.params)
        except ParamFileError as exc:
            raise OptionError(f"--params: {exc}") from None
    raise_fd_limit(3 * args.count + 64)
    vehicles: list[VehicleApp] = []
    readiness: KernelReadiness | None = None
    shipped: dict[str, Gains] | None = None
    try:
        for i, endpoints in enumerate(plans):
            sysid = args.sysid + i
            lat, lon = local_to_global(0.0, i * args.spacing_m, home)
            mine = Home(lat, lon, home.alt_m)
            vargs = argparse.Namespace(**vars(args))
            vargs.seed = args.seed + i  # each vehicle its own gusts
            # The first vehicle loads the gains files; the others start from what it read
            # (before its parameter section changed any of them).
            flight = flight_from_args(vargs, shipped)
            shipped = shipped if shipped is not None else dict(flight.gains)
            if readiness is None:
                readiness = KernelReadiness(flight.plant, flight.controller,
                                            args.background_warmup, args.kernel_compile,
                                            entry_kind(flight))
            try:
                vehicles.append(build_vehicle(args, argv, flight=flight, sysid=sysid,
                                              home=mine, endpoints=endpoints, key=key,
                                              readiness=readiness, store=store))
            except OSError as exc:
                raise OptionError(f"vehicle {i} (sysid {sysid}): {exc.strerror or exc}; "
                                  "is another vehicle or fleet on these ports?") from None
    except BaseException:
        for v in vehicles:
            v.links.close()
        raise
    assert readiness is not None
    first = vehicles[0]
    flight = first.vehicle.flight

    save_state = {"failed_at": -math.inf}

    def after_pass() -> None:
        flush_params(store, vehicles, save_state)

    loop = FleetLoop([v.loop for v in vehicles], args.speedup, readiness=readiness,
                     after_pass=after_pass if store is not None else None)
    workers = worker_count(args)
    lines = [f"autopilot: fleet of {args.count} tricopters ({flight.controller}, "
             f"{flight.plant} plant, {flight.sensing_name} sensing), sysids "
             f"{args.sysid}..{vehicles[-1].sysid}, "
             f"{args.spacing_m:g} m apart east of {home.lat_deg:.6f},{home.lon_deg:.6f},"
             f"{home.alt_m:g}; speedup {args.speedup:g}x{'; signing on' if key else ''}"
             f"{f'; {workers} worker processes' if workers > 1 else ''}"]
    for i, v in enumerate(vehicles):
        outs, ins = v.where()
        lines.append(f"autopilot: vehicle {i} sysid {v.sysid} home {v.home.lat_deg:.7f},"
                     f"{v.home.lon_deg:.7f},{v.home.alt_m:g}; sending to {outs}; "
                     f"listening on {ins}")
    return App(first.links, first.vehicle, first.protocol, loop, "\n".join(lines), readiness,
               vehicles, store, sdk_ports_left_out(args, plans), workers)


def flush_params(store: ParamSections | None, vehicles: list[VehicleApp],
                 state: dict[str, float]) -> None:
    """Write the fleet's parameter file if a section changed (once per pass); on failure
    say so once to the vehicles whose changes are pending, retry each SAVE_RETRY_S (wall;
    ``state`` keeps the last failure's time)."""
    if store is None or not store.dirty:
        return
    now = time.monotonic()
    if now - state["failed_at"] < SAVE_RETRY_S:
        return
    pending = set(store.dirty)
    try:
        store.flush()
    except (OSError, ValueError) as exc:
        first_failure = state["failed_at"] == -math.inf
        state["failed_at"] = now
        if first_failure:
            text = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            for v in vehicles:
                if v.sysid in pending:
                    v.vehicle.say(f"Parameters not saved: {text}"[:200], 4)
        return
    state["failed_at"] = -math.inf


def raise_fd_limit(wanted: int) -> None:
    """Raise the soft open-file limit towards ``wanted`` (a fleet has 2-3 sockets per
    vehicle), within the hard limit; nothing if it is high enough or cannot change."""
    try:
        import resource
    except ImportError:  # not on POSIX
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY or soft >= wanted:
        return
    target = wanted if hard == resource.RLIM_INFINITY else min(wanted, hard)
    try:
        resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
    except (ValueError, OSError):
        pass
