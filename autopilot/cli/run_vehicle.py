"""One vehicle of `autopilot run`: its parameters, links, protocol and real-time loop,
built the same way for a single vehicle and for each of a fleet's."""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

from autopilot.cli.options import OptionError
from autopilot.cli.realtime import RealtimeLoop
from autopilot.cli.run_options import given_params
from autopilot.flight.flight import Flight
from autopilot.flight.kernel_readiness import KernelReadiness
from autopilot.link.endpoints import Endpoint
from autopilot.link.transport import UdpLinks
from autopilot.mavlink.param_file import ParamFileError, ParamSections, load_params, save_params
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.param_spec import ParamSpec
from autopilot.mavlink.params_table import apply_all, apply_param, param_specs
from autopilot.mavlink.vehicle_protocol import VehicleProtocol
from autopilot.mission.model import Home
from autopilot.vehicle.vehicle import Vehicle

FLEET_SYSID_NAMES = ("SYSID_THISMAV", "MAV_SYSID")


@dataclass
class VehicleApp:
    """One vehicle of the process: its links, vehicle, protocol and (member) loop."""

    sysid: int
    home: Home
    links: UdpLinks
    vehicle: Vehicle
    protocol: VehicleProtocol
    loop: RealtimeLoop
    endpoints: list[Endpoint]

    def where(self) -> tuple[str, str]:
        """(where it sends, where it listens) for the banner."""
        outs = [e.url for e in self.endpoints if e.mode == "out"]
        ins = [f"udpin:{h}:{p}" for i, e in enumerate(self.endpoints) if e.mode == "in"
               for h, p in [self.links.local_address(i)]]
        return ", ".join(outs) or "nobody", ", ".join(ins) or "replies only"


def build_vehicle(args: argparse.Namespace, argv: list[str], *, flight: Flight, sysid: int,
                  home: Home, endpoints: list[Endpoint], key: bytes | None,
                  readiness: KernelReadiness,
                  store: ParamSections | None = None) -> VehicleApp:
    """One vehicle: its parameters, links, protocol and member loop (used for one vehicle
    and for each of a fleet's).

    Parameters: with ``store`` (a fleet's file) the vehicle reads and saves its own
    section, and its sysid is its place in the fleet (SYSID_THISMAV / MAV_SYSID in the
    section are ignored, and a PARAM_SET of them is refused: in a fleet ``--sysid``
    numbers the vehicles); else ``--params`` is one vehicle's flat file, as before.
    """
    vehicle = Vehicle(flight, home)
    fleet = store is not None

    def table(sysid: int) -> tuple[ParamSpec, ...]:
        return param_specs(flight.gains, flight.controller, vehicle.settings,
                           args.wind_m_s or 0.0, args.wind_dir_deg or 0.0, sysid=sysid,
                           control=flight.settings, sensors=flight.sensors)

    specs = table(sysid)
    saved: dict[str, float] = {}
    if store is not None:
        try:
            saved = store.values(sysid, specs)
        except ParamFileError as exc:
            raise OptionError(f"--params: {exc}") from None
        for name in given_params(argv) | set(FLEET_SYSID_NAMES):
            saved.pop(name, None)
    elif args.params:
        try:
            saved = load_params(args.params, specs)
        except FileNotFoundError:
            saved = {}
        except ParamFileError as exc:
            raise OptionError(f"--params: {exc}") from None
        for name in given_params(argv):
            saved.pop(name, None)
        from_file = int(saved.get("SYSID_THISMAV", saved.get("MAV_SYSID", sysid)))
        if from_file != sysid:  # set over MAVLink last run: in effect from this start
            sysid = args.sysid = from_file
            specs = table(sysid)
    holder: dict[str, ParamServer] = {}

    def on_change(name: str, value: float) -> None:
        server = holder["server"]
        if fleet and name in FLEET_SYSID_NAMES:
            vehicle.say(f"{name}: a fleet's sysids are --sysid + i", 4)
            raise ValueError("sysid fixed in a fleet")
        apply_param(vehicle, name, value, server.values)
        if store is not None:
            store.put(sysid, server.values)  # written once per pass (flush_params)
        elif args.params:
            try:
                save_params(args.params, server.values)
            except OSError as exc:
                vehicle.say(f"Parameters not saved: {exc.strerror or exc}", 4)

    server = ParamServer(specs, values=saved, on_change=on_change, sysid=sysid)
    holder["server"] = server
    apply_all(vehicle, server.values, specs)
    links = UdpLinks(endpoints, sysid=sysid, compid=1, signing_key=key)
    try:
        scale = args.speedup if args.link_timeouts == "wall" else 1.0
        protocol = VehicleProtocol(vehicle, server, sysid=sysid, compid=1,
                                   unix_start_s=time.time(), link_time_scale=scale)
        loop = RealtimeLoop(links, protocol, args.speedup, readiness=readiness)
    except BaseException:
        links.close()
        raise
    return VehicleApp(sysid, home, links, vehicle, protocol, loop, list(endpoints))
