"""The `autopilot run` command line: its parser, defaults and checks of single values."""

from __future__ import annotations

import argparse
import math
import os

from autopilot.cli.options import OptionError, add_sensors_option, add_sim_options
from autopilot.link.signing_key import SigningKeyError, load_signing_key
from autopilot.mavlink.params_table import gain_names
from autopilot.mission.model import Home

DEFAULT_OUTS = ("udpout:127.0.0.1:14550", "udpout:127.0.0.1:14540")
# (a fleet's shared endpoint and first SDK port: DEFAULT_FLEET_OUT, DEFAULT_SDK_OUT)
DEFAULT_LISTEN = "udpin:127.0.0.1:14560"
DEFAULT_ENDPOINTS = (*DEFAULT_OUTS, DEFAULT_LISTEN)
MAX_SPEEDUP = 1000.0
MIN_COUNT, MAX_COUNT = 1, 255
MAX_FLEET_SYSID = 250
VEHICLES_PER_WORKER = 40
"""``--workers auto``: one worker process per this many vehicles, at most one per core."""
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
    p.add_argument("--workers", default="auto", metavar="W",
                   help="a fleet's worker processes behind this command: auto (default: one "
                        f"per {VEHICLES_PER_WORKER} vehicles, at most one per core) or "
                        "1..N; the ports, routing and parameter file are those of one")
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
    add_sensors_option(p, "realistic")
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


def read_signing_key(path: str) -> bytes:
    """The 32-byte signing key of a key file (``autopilot.link.signing_key``)."""
    try:
        return load_signing_key(path)
    except SigningKeyError as exc:
        raise OptionError(f"--signing-key-file: {exc}") from None


def given_params(argv: list[str]) -> set[str]:
    """Parameter names set explicitly by command-line options in ``argv``."""
    names: set[str] = set()
    flags = {a.split("=", 1)[0] for a in argv if a.startswith("--")}
    for flag, params in GIVEN_FLAGS.items():
        if flag in flags:
            names.update(params)
    if "--gains" in flags:
        names.update(gain_names())
    return names


def check_speedup(speedup: float) -> None:
    """``--speedup`` in (0, MAX_SPEEDUP] (OptionError)."""
    if not (speedup > 0 and speedup <= MAX_SPEEDUP):
        raise OptionError(f"--speedup must be in (0, {MAX_SPEEDUP:g}], got {speedup}")


def auto_workers(count: int, cpus: int | None = None) -> int:
    """Workers for ``--workers auto``: ceil(count / VEHICLES_PER_WORKER), at most the
    cores (``cpus``, default this machine's), at least 1."""
    cpus = cpus if cpus is not None else (os.cpu_count() or 1)
    return max(1, min(cpus, math.ceil(count / VEHICLES_PER_WORKER)))


def worker_count(args: argparse.Namespace) -> int:
    """``--workers`` as a number for ``--count`` vehicles (OptionError if not auto or
    1..count)."""
    if args.workers == "auto":
        return auto_workers(args.count)
    try:
        n = int(args.workers)
    except ValueError:
        n = 0
    if not 1 <= n <= args.count:
        raise OptionError(f"--workers must be auto or 1..{args.count} (--count), "
                          f"got {args.workers}")
    return n


def check_fleet_options(args: argparse.Namespace) -> None:
    """``--count``, ``--workers``, ``--sysid`` and ``--spacing-m`` (OptionError), before
    any socket opens."""
    if not MIN_COUNT <= args.count <= MAX_COUNT:
        raise OptionError(f"--count must be {MIN_COUNT}..{MAX_COUNT}, got {args.count}")
    worker_count(args)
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
