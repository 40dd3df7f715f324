"""`autopilot [run] [options]`: the real-time MAVLink 2 vehicle.

Endpoints: by default it sends to udpout:127.0.0.1:14550 (ground stations) and
udpout:127.0.0.1:14540 (SDKs, offboard) like PX4 SITL, and listens on
udpin:127.0.0.1:14560 (``--listen``).  Any ``--out`` replaces that whole default list (as
PX4's ``mavlink start`` does), the listen address included: with ``--out``, the vehicle
listens only where ``--listen`` says; give either several times for several endpoints,
``--listen none`` for no listening socket (replies only).  Every socket binds to the
address given, or to loopback (a udpout to another host: to the interface that routes
there), never to 0.0.0.0 unless a URL says so.

Who gets what (``autopilot.link.transport``): ``--out`` endpoints always get telemetry;
a sender becomes a telemetry peer only by a HEARTBEAT (with signing on, a correctly
signed one), and stops being one after 10 s of silence on the link clock (below); at
most 16 such peers.  Anyone else who sends a valid message gets its direct answers, on
the link it came from, and nothing more.

Parameters: ``--params FILE`` restores the MAVLink parameters saved there and saves
every change (atomically).  Options given on the command line (``--controller``,
``--gains``, ``--wind-m-s``, ``--wind-dir-deg``, ``--sysid``) win over the file for the
parameters they set; the file restores every other one.  SYSID_THISMAV (MAV_SYSID) set
over MAVLink takes effect at the next start, as in ArduPilot: the file's id is then the
vehicle's unless ``--sysid`` is given.

Link timeouts: the GCS-heartbeat failsafe (FS_GCS_TIMEOUT), the guided-target timeout
(GUID_TIMEOUT), the mission/command retry timers and the peers' 10 s expiry count
wall-clock seconds of the link (simulated time / speedup) by default, since peers send
on the wall clock; ``--link-timeouts sim`` makes them plain simulated time.

First start: the vehicle heartbeats at once and boots while its closed loop compiles
(10-20 s on an empty numba cache, a fraction of a second to load from a warm one):
HEARTBEAT ``MAV_STATE_BOOT``, arming refused with "PreArm: System not initialised",
EKF_STATUS_REPORT uninitialised, parameters and missions served as usual.  The console
gets a line per kernel and ``kernels ready in X s`` (also a STATUSTEXT), then the vehicle
is STANDBY.  On an empty cache the closed loop compiles in a child process
(``--kernel-compile process``, the default; ``thread`` compiles in this process, whose
GIL it then shares with the loop).  After a compile (not a cache load),
``--background-warmup`` (default
``plant``: the other controllers of the plant; ``all``; ``none``) compiles the entries a
CTRL_TYPE change would need in a low-priority ``python -m autopilot.flight.warmup``
(``autopilot.flight.kernel_readiness``).

Signing: ``--signing-key-file FILE`` holds one line, 64 hex digits (the 32-byte key) or
a passphrase (its SHA-256 is the key, as MAVProxy's ``signing setup``).

A fleet (``--count N``, 2..255; 1, the default, is everything above, unchanged): N full
MAVLink vehicles in this process, each with its own parameters, mission, modes,
failsafes, streams and sockets, run by one ``autopilot.cli.fleet.FleetLoop`` (one
thread, one simulated clock, one pacing loop, one selector over every socket; the
kernels are made ready once, ``KernelReadiness`` shared).
- Vehicle i (0-based) has sysid ``--sysid`` + i; a fleet's sysids must lie in 1..250
  (251-255 are ground stations'), checked before any socket opens.  Its home (and so
  its HOME_POSITION and GLOBAL_POSITION_INT) is ``--home`` moved i * ``--spacing-m``
  (default 5) metres east, as ArduPilot's ``sim_vehicle.py --auto-offset-line 90,5``
  gives each instance its own home; its local frame starts at (0, 0, 0) about it.
  Its gusts are seeded ``--seed`` + i.
- Endpoints, as PX4's multi-vehicle SITL: every vehicle sends to the shared ground
  station endpoint ``udpout:127.0.0.1:14550`` (``--out`` URLs replace it, for every
  vehicle; nothing else), to its own SDK port ``--sdk-out`` port + i (default
  ``udpout:127.0.0.1:14540``: 14540+i; ``--sdk-out none``: no SDK endpoints), and listens
  on ``--listen`` port + i (default ``udpin:127.0.0.1:14560``: 14560+i; one URL, the
  first vehicle's; port 0: each vehicle an ephemeral port; ``none``: replies only).  As
  PX4 keeps its per-instance ports beside a changed GCS address, ``--out`` leaves the
  SDK and listen ports in place.  An SDK port that equals a shared endpoint is not added
  twice (vehicle 10's 14550 with the defaults); with more than 20 vehicles on the
  default ports the SDK ports 14560.. are other vehicles' listen ports: a warning says
  so, and datagrams from the fleet's own sockets are dropped.
- Routing (``FleetLoop``): a message with a target_system is handled by that vehicle
  only, whichever vehicle's socket it reached, and answered from that vehicle's own
  sockets; target 0 and untargeted messages (a GCS HEARTBEAT) reach every vehicle;
  copies of one message sent to every vehicle (QGroundControl, pymavlink ``udpin`` with
  several senders) are handled once.
- ``--params FILE`` keeps one section per sysid (``sysid_1:``, ``sysid_2:``, ...;
  ``autopilot.mavlink.param_server.ParamSections``); each vehicle restores its own
  section, its changes go to its section only, and the process (the file's one writer)
  rewrites the file atomically at most once per pass, keeping the sections of sysids
  not running.  In a fleet SYSID_THISMAV / MAV_SYSID are the vehicle's place: ignored in
  the file, refused over MAVLink.
- A socket that cannot be bound (another fleet on these ports) is a start-up error
  naming the vehicle, its sysid and the port; every socket opened so far is closed
  and nothing is started (exit 2).  The banner is one line for the fleet, then one per
  vehicle (sysid, home, endpoints); one vehicle's banner is the single line above.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from autopilot.cli.options import OptionError, add_sim_options, flight_from_args
from autopilot.link.signing_key import SigningKeyError, load_signing_key
from autopilot.mission.model import Home

if TYPE_CHECKING:
    from autopilot.cli.fleet import FleetLoop
    from autopilot.cli.realtime import RealtimeLoop
    from autopilot.control.gains import Gains
    from autopilot.flight.flight import Flight
    from autopilot.flight.kernel_readiness import KernelReadiness
    from autopilot.link.transport import Endpoint, UdpLinks
    from autopilot.mavlink.param_server import ParamSections
    from autopilot.mavlink.vehicle_protocol import VehicleProtocol
    from autopilot.vehicle.vehicle import Vehicle

DEFAULT_OUTS = ("udpout:127.0.0.1:14550", "udpout:127.0.0.1:14540")
# (a fleet's shared endpoint and first SDK port: DEFAULT_FLEET_OUT, DEFAULT_SDK_OUT)
DEFAULT_LISTEN = "udpin:127.0.0.1:14560"
DEFAULT_ENDPOINTS = (*DEFAULT_OUTS, DEFAULT_LISTEN)
MAX_SPEEDUP = 1000.0
MIN_COUNT, MAX_COUNT = 1, 255
MAX_FLEET_SYSID = 250
DEFAULT_FLEET_OUT = DEFAULT_OUTS[0]
DEFAULT_SDK_OUT = DEFAULT_OUTS[1]
GIVEN_FLAGS = {"--controller": ("CTRL_TYPE",), "--wind-m-s": ("SIM_WIND_SPD",),
               "--wind-dir-deg": ("SIM_WIND_DIR",), "--sysid": ("SYSID_THISMAV", "MAV_SYSID")}


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of the vehicle."""
    p = argparse.ArgumentParser(
        prog="autopilot",
        description="Simulated tri-copter speaking MAVLink 2 (ArduCopter modes).",
        epilog="Subcommands: fly, tune, step-response, campaign (see `autopilot --help`).")
    add_sim_options(p)
    p.add_argument("--speedup", type=float, default=1.0,
                   help="simulated seconds per wall second (default 1)")
    p.add_argument("--out", action="append", metavar="URL", default=None,
                   help="udpout:HOST:PORT that always gets telemetry; replaces the defaults "
                        f"({', '.join(DEFAULT_ENDPOINTS)}), the listen address included; "
                        "repeatable.  A fleet: replaces only the shared ground-station "
                        f"endpoint ({DEFAULT_FLEET_OUT}) of every vehicle")
    p.add_argument("--listen", action="append", metavar="URL", default=None,
                   help=f"udpin:HOST:PORT to listen on (default {DEFAULT_LISTEN} unless "
                        "--out is given), or 'none' for replies only; binds to HOST "
                        "(0.0.0.0 only if you write it); repeatable.  A fleet: one URL, the "
                        "first vehicle's (vehicle i: its port + i; port 0: ephemeral)")
    p.add_argument("--sysid", type=int, default=1,
                   help="MAVLink system id (default 1); a fleet's first: vehicle i is sysid + i")
    p.add_argument("--count", type=int, default=1, metavar="N",
                   help=f"vehicles in this process, {MIN_COUNT}..{MAX_COUNT} (default 1); "
                        "each a full MAVLink vehicle (see --sdk-out, --listen)")
    p.add_argument("--spacing-m", type=float, default=5.0, metavar="M",
                   help="a fleet's vehicle i has its home i*M metres east of --home "
                        "(default 5, as ArduPilot's --auto-offset-line 90,5)")
    p.add_argument("--sdk-out", metavar="URL", default=None,
                   help=f"a fleet's SDK endpoint: vehicle i sends to its port + i (default "
                        f"{DEFAULT_SDK_OUT}, as PX4's 14540+i), or 'none'")
    p.add_argument("--home", default="47.397742,8.545594,488",
                   help="home LAT,LON,ALT (deg, deg, m AMSL)")
    p.add_argument("--params", metavar="FILE",
                   help="MAVLink parameter file (YAML: NAME: value; a fleet's: one section "
                        "sysid_N: per vehicle)")
    p.add_argument("--signing-key-file", metavar="FILE",
                   help="MAVLink 2 signing key (raw 32 bytes, 64 hex digits or passphrase)")
    p.add_argument("--link-timeouts", choices=("wall", "sim"), default="wall",
                   help="clock of the link timeouts (GCS heartbeat failsafe, guided target "
                        "age, mission/command retries): wall (default: simulated time / "
                        "speedup, as peers send on the wall clock) or sim")
    p.add_argument("--background-warmup", choices=("plant", "all", "none"), default="plant",
                   help="after compiling the vehicle's closed loop on an empty cache, also "
                        "compile (in a low-priority process) the closed loops of the plant's "
                        "other controllers (default), every other entry, or none; "
                        "TRICOPTER_NO_WARMUP=1 means none")
    p.add_argument("--kernel-compile", choices=("process", "thread"), default="process",
                   help="where the vehicle's closed loop compiles on an empty cache while "
                        "it boots: a child process that fills the disk cache, then loaded "
                        "here (default: heartbeats keep their pace), or a thread here")
    return p


def parse_home(text: str) -> Home:
    """Home from ``LAT,LON,ALT``; OptionError for anything else."""
    parts = text.split(",")
    try:
        lat, lon, alt = (float(v) for v in parts)
    except ValueError:
        raise OptionError(f"--home must be LAT,LON,ALT in degrees and metres, got {text!r}") \
            from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and -1000 <= alt <= 10000):
        raise OptionError(f"--home out of range: {text!r}")
    return Home(lat, lon, alt)


def endpoints_from_args(out: list[str] | None, listen: list[str] | None) -> list[Endpoint]:
    """The vehicle's endpoints from ``--out`` and ``--listen`` (see the module doc)."""
    from autopilot.link.transport import parse_endpoint

    try:
        outs = [parse_endpoint(u) for u in (out or DEFAULT_OUTS)]
    except ValueError as exc:
        raise OptionError(f"--out: {exc}") from None
    urls = listen if listen is not None else ([] if out else [DEFAULT_LISTEN])
    if any(u.strip().lower() == "none" for u in urls):
        if len(urls) > 1:
            raise OptionError("--listen none cannot be combined with other --listen URLs")
        urls = []
    ins = []
    for url in urls:
        try:
            endpoint = parse_endpoint(url)
        except ValueError as exc:
            raise OptionError(f"--listen: {exc}") from None
        if endpoint.mode != "in":
            raise OptionError(f"--listen {url}: want udpin:HOST:PORT (or 'none'); "
                              "--out is for udpout endpoints")
        ins.append(endpoint)
    return outs + ins


def read_signing_key(path: str) -> bytes:
    """The 32-byte signing key of a key file (``autopilot.link.signing_key``)."""
    try:
        return load_signing_key(path)
    except SigningKeyError as exc:
        raise OptionError(f"--signing-key-file: {exc}") from None


def given_params(argv: list[str]) -> set[str]:
    """Parameter names set explicitly by command-line options in ``argv``."""
    from autopilot.mavlink.params_table import gain_names

    names: set[str] = set()
    flags = {a.split("=", 1)[0] for a in argv if a.startswith("--")}
    for flag, params in GIVEN_FLAGS.items():
        if flag in flags:
            names.update(params)
    if "--gains" in flags:
        names.update(gain_names())
    return names


def main(argv: list[str] | None = None) -> int:
    """Run the vehicle (or fleet) until Ctrl-C or SIGTERM; exit 0 then, 2 for bad options."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    try:
        app = build_app(args, argv)
    except (OptionError, OSError, ValueError) as exc:
        print(f"autopilot: {exc}", file=sys.stderr)
        return 2
    stopping = {"flag": False}

    def on_signal(signum: int, frame: FrameType | None) -> None:
        del signum, frame
        stopping["flag"] = True

    old = signal.signal(signal.SIGTERM, on_signal)
    wall0 = time.monotonic()
    try:
        print(app.banner, flush=True)
        for warning in app.warnings:
            print(f"autopilot: {warning}", file=sys.stderr, flush=True)
        app.loop.run(lambda: stopping["flag"])
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, old)
        app.close()
    print(exit_summary(app, time.monotonic() - wall0), file=sys.stderr, flush=True)
    return 0


def exit_summary(app: App, wall_s: float) -> str:
    """The line printed on exit: simulated and wall time, pacing and link counters (a
    fleet's: summed over its vehicles, with its routing counters)."""
    from autopilot.cli.fleet import FleetLoop
    from autopilot.link.transport import LinkStats

    if isinstance(app.loop, FleetLoop):
        st = app.loop.totals()
        ln = LinkStats()
        for v in app.vehicles:
            for f in fields(LinkStats):
                setattr(ln, f.name, getattr(ln, f.name) + getattr(v.links.stats, f.name))
        who = f"fleet of {len(app.vehicles)}"
        routing = (f"routing: {st.routed} routed, {st.broadcasts} to all, {st.copies} copies "
                   f"dropped, {st.own_echoes} own echoes; ")
    else:
        st, ln = app.loop.stats, app.links.stats
        who, routing = "", ""
    return (f"autopilot: {who + ' ' if who else ''}stopped at {app.vehicle.t_s:.1f} s "
            f"simulated after {wall_s:.1f} s "
            f"wall ({st.resyncs} resyncs, {st.dropped_sim_s:.1f} s dropped, "
            f"{st.late_passes} late passes of {st.passes}, max lag {st.max_behind_s:.3f} s; "
            f"{routing}"
            f"link: {ln.messages_received} messages in, {ln.parse_errors} parse errors, "
            f"{ln.unknown_messages} unknown, {ln.bad_signatures} bad signatures, "
            f"{ln.unsigned_received} unsigned, {ln.send_errors} send errors, "
            f"{ln.peers_refused} peers refused; "
            f"{st.handler_errors} handler errors)")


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


def check_fleet_options(args: argparse.Namespace) -> None:
    """``--count``, ``--sysid`` and ``--spacing-m`` (OptionError), before any socket opens."""
    if not MIN_COUNT <= args.count <= MAX_COUNT:
        raise OptionError(f"--count must be {MIN_COUNT}..{MAX_COUNT}, got {args.count}")
    if not math.isfinite(args.spacing_m):
        raise OptionError(f"--spacing-m must be a finite distance, got {args.spacing_m}")
    if args.count == 1:
        if not 1 <= args.sysid <= 255:
            raise OptionError(f"--sysid must be 1..255, got {args.sysid}")
        if args.sdk_out is not None:
            raise OptionError("--sdk-out is for a fleet (--count > 1); one vehicle's "
                              "endpoints are all --out URLs")
        return
    last = args.sysid + args.count - 1
    if not 1 <= args.sysid <= MAX_FLEET_SYSID or last > MAX_FLEET_SYSID:
        raise OptionError(f"--sysid {args.sysid} with --count {args.count} gives sysids "
                          f"{args.sysid}..{last}; a fleet's sysids must be 1..{MAX_FLEET_SYSID}"
                          f" (251-255 are ground stations'), so --sysid must be 1.."
                          f"{max(1, MAX_FLEET_SYSID - args.count + 1)}")


def _nth(endpoint: Endpoint, i: int, option: str, count: int) -> Endpoint:
    """``endpoint`` with its port moved up by ``i`` (vehicle i of a fleet)."""
    from autopilot.link.endpoints import Endpoint as _Endpoint

    if endpoint.port == 0:
        return endpoint  # every vehicle its own ephemeral port
    if endpoint.port + count - 1 > 65535:
        raise OptionError(f"{option} {endpoint.url}: {count} vehicles need ports "
                          f"{endpoint.port}..{endpoint.port + count - 1}, beyond 65535")
    return _Endpoint(endpoint.mode, endpoint.host, endpoint.port + i)


def fleet_endpoints(args: argparse.Namespace) -> list[list[Endpoint]]:
    """Each vehicle's endpoints in a fleet (see the module doc), validated, no socket
    opened: the shared ``--out`` endpoints first (the same in every vehicle, so a peer
    key means the same socket role in each), then vehicle i's SDK out (``--sdk-out``
    port + i, left out where it is a shared endpoint) and listen (``--listen`` port + i)."""
    from autopilot.link.transport import parse_endpoint

    def parse(url: str, option: str, mode: str) -> Endpoint:
        try:
            endpoint = parse_endpoint(url)
        except ValueError as exc:
            raise OptionError(f"{option}: {exc}") from None
        if endpoint.mode != mode:
            raise OptionError(f"{option} {url}: want udp{mode}:HOST:PORT")
        return endpoint

    count = args.count
    shared = [parse(u, "--out", "out") for u in (args.out or [DEFAULT_FLEET_OUT])]
    sdk_url = args.sdk_out or DEFAULT_SDK_OUT
    sdk = None if sdk_url.strip().lower() == "none" else parse(sdk_url, "--sdk-out", "out")
    if sdk is not None and sdk.port == 0:
        raise OptionError(f"--sdk-out {sdk_url}: needs a port")
    listen_urls = args.listen if args.listen is not None else [DEFAULT_LISTEN]
    if len(listen_urls) != 1:
        raise OptionError("--listen with --count > 1 takes one URL, the first vehicle's "
                          "(vehicle i listens on its port + i), or 'none'")
    listen = (None if listen_urls[0].strip().lower() == "none"
              else parse(listen_urls[0], "--listen", "in"))
    shared_addrs = {(e.host, e.port) for e in shared}
    listens = ([_nth(listen, i, "--listen", count) for i in range(count)]
               if listen is not None else [])
    listen_addrs = {(e.host, e.port) for e in listens if e.port}
    out: list[list[Endpoint]] = []
    for i in range(count):
        endpoints = list(shared)
        if sdk is not None:
            mine = _nth(sdk, i, "--sdk-out", count)
            if (mine.host, mine.port) not in shared_addrs | listen_addrs:
                endpoints.append(mine)
        if listens:
            endpoints.append(listens[i])
        out.append(endpoints)
    return out


def sdk_ports_left_out(args: argparse.Namespace, plans: list[list[Endpoint]]) -> list[str]:
    """A warning naming the vehicles whose SDK port is one of the fleet's listen ports
    (more than 20 vehicles on the default ports): ``fleet_endpoints`` leaves those out,
    since no SDK could bind them."""
    from autopilot.link.transport import parse_endpoint

    url = args.sdk_out or DEFAULT_SDK_OUT
    if url.strip().lower() == "none":
        return []
    sdk = parse_endpoint(url)
    listens = {(e.host, e.port) for plan in plans for e in plan if e.mode == "in"}
    missing = [i for i in range(len(plans)) if (sdk.host, sdk.port + i) in listens]
    if not missing:
        return []
    return [f"vehicles {missing[0]}..{missing[-1]} have no SDK endpoint: their SDK ports "
            f"{sdk.port + missing[0]}..{sdk.port + missing[-1]} are the fleet's own listen "
            "ports; move the ranges apart with --sdk-out or --listen"]


def build_app(args: argparse.Namespace, argv: list[str]) -> App:
    """Everything the process runs, built from parsed options (no loop started).

    One vehicle (``--count 1``): exactly as before.  A fleet: ``check_fleet_options``
    and ``fleet_endpoints`` first (nothing opened), then vehicle by vehicle
    (``build_vehicle``); if any socket cannot be bound ("two fleets on the same ports"),
    every socket opened so far is closed and an OptionError names the vehicle and port.
    """
    from autopilot.cli.fleet import FleetLoop
    from autopilot.flight.kernel_readiness import KernelReadiness
    from autopilot.mavlink.param_server import ParamFileError, ParamSections
    from autopilot.mission.geo import local_to_global

    if not (args.speedup > 0 and args.speedup <= MAX_SPEEDUP):
        raise OptionError(f"--speedup must be in (0, {MAX_SPEEDUP:g}], got {args.speedup}")
    check_fleet_options(args)
    home = parse_home(args.home)
    key = read_signing_key(args.signing_key_file) if args.signing_key_file else None
    if args.params and not Path(args.params).resolve().parent.is_dir():
        raise OptionError(f"--params: no directory for {args.params}")
    if args.count == 1:
        endpoints = endpoints_from_args(args.out, args.listen)
        flight = flight_from_args(args)
        readiness = KernelReadiness(flight.plant, flight.controller, args.background_warmup,
                                    args.kernel_compile)
        one = build_vehicle(args, argv, flight=flight, sysid=args.sysid, home=home,
                            endpoints=endpoints, key=key, readiness=readiness)
        outs, ins = one.where()
        banner = (f"autopilot: sysid {one.sysid} tricopter ({flight.controller}, "
                  f"{flight.plant} plant) home {home.lat_deg:.6f},{home.lon_deg:.6f},"
                  f"{home.alt_m:g}; sending to {outs}; listening on "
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
                                            args.background_warmup, args.kernel_compile)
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
    lines = [f"autopilot: fleet of {args.count} tricopters ({flight.controller}, "
             f"{flight.plant} plant), sysids {args.sysid}..{vehicles[-1].sysid}, "
             f"{args.spacing_m:g} m apart east of {home.lat_deg:.6f},{home.lon_deg:.6f},"
             f"{home.alt_m:g}; speedup {args.speedup:g}x{'; signing on' if key else ''}"]
    for i, v in enumerate(vehicles):
        outs, ins = v.where()
        lines.append(f"autopilot: vehicle {i} sysid {v.sysid} home {v.home.lat_deg:.7f},"
                     f"{v.home.lon_deg:.7f},{v.home.alt_m:g}; sending to {outs}; "
                     f"listening on {ins}")
    return App(first.links, first.vehicle, first.protocol, loop, "\n".join(lines), readiness,
               vehicles, store, sdk_ports_left_out(args, plans))


SAVE_RETRY_S = 1.0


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


FLEET_SYSID_NAMES = ("SYSID_THISMAV", "MAV_SYSID")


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
    from autopilot.cli.realtime import RealtimeLoop
    from autopilot.link.transport import UdpLinks
    from autopilot.mavlink.param_server import (
        ParamFileError,
        ParamServer,
        ParamSpec,
        load_params,
        save_params,
    )
    from autopilot.mavlink.params_table import apply_all, apply_param, param_specs
    from autopilot.mavlink.vehicle_protocol import VehicleProtocol
    from autopilot.vehicle.vehicle import Vehicle

    vehicle = Vehicle(flight, home)
    fleet = store is not None

    def table(sysid: int) -> tuple[ParamSpec, ...]:
        return param_specs(flight.gains, flight.controller, vehicle.settings,
                           args.wind_m_s or 0.0, args.wind_dir_deg or 0.0, sysid=sysid,
                           control=flight.settings)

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


if __name__ == "__main__":
    sys.exit(main())
