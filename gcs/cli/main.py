"""`gcs` entry point: the terminal ground station, or a headless subcommand.

    gcs [--connect URL] [--missions DIR] [--tlog FILE]   the Textual app
    gcs upload FILE [--sysid N]                          upload a mission file
    gcs download [--out FILE] [--sysid N]                download the vehicle's mission
    gcs fly FILE [--controller N|LABEL] [--json] ...     fly a mission, print metrics
    gcs fly FLEET.yaml [--json]                          fly a fleet file (many vehicles)
    gcs vehicles [--json] [--listen-s S]                 list the vehicles on the port
    gcs plot FILE.tlog -o FILE.png                       plot a recorded flight

Mission files may be YAML, QGroundControl .plan or QGC WPL 110. ``--signing-key-file
FILE`` (app and every link subcommand) signs the link with the vehicle's key. ``--sysid
N`` chooses the vehicle when several send to the port (default: the first heard). Errors
print one line and exit non-zero.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gcs.cli.headless import cmd_download, cmd_fly, cmd_plot, cmd_upload
from gcs.cli.headless_fleet import LISTEN_S, cmd_vehicles
from gcs.cli.session import CliError, signing_key
from gcs.link.vehicle_link import DEFAULT_URL

SUBCOMMANDS = ("upload", "download", "fly", "vehicles", "plot")


def _connect_option(p: argparse.ArgumentParser, headless: bool = True) -> None:
    p.add_argument("--connect", default=DEFAULT_URL, metavar="URL",
                   help=f"MAVLink endpoint (default {DEFAULT_URL}: listen for the vehicle)")
    if headless:
        p.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                       help="how long to wait for the vehicle's heartbeat (default 10 s)")
    p.add_argument("--signing-key-file", metavar="FILE", default=None,
                   help="MAVLink 2 signing key, the vehicle's (one line: 64 hex digits or a "
                        "passphrase, whose SHA-256 is the key)")
    p.add_argument("--tlog", metavar="FILE", default=None,
                   help="telemetry log to write (default: logs/gcs-DATE-TIME.tlog for fly and "
                        "the app, none for upload/download)")


def _sysid(text: str) -> int:
    """A --sysid value: a whole number 1..255."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number 1..255, got {text!r}") \
            from None
    if not 1 <= value <= 255:
        raise argparse.ArgumentTypeError(f"must be a whole number 1..255, got {value}")
    return value


def app_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gcs",
                                description="Terminal ground station for the tri-copter.",
                                epilog="Subcommands: " + ", ".join(SUBCOMMANDS)
                                + " (gcs SUBCOMMAND --help)")
    _connect_option(p, headless=False)
    p.add_argument("--missions", metavar="DIR", default="missions",
                   help="folder of mission files (default ./missions)")
    p.add_argument("--log-dir", metavar="DIR", default="logs",
                   help="where the default .tlog goes (default ./logs)")
    return p


def sub_parser(name: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"gcs {name}")
    if name == "plot":
        p.description = "Paper-style 3-D and 2-D track plots of a recorded flight."
        p.add_argument("tlog_file", metavar="FILE.tlog")
        p.add_argument("-o", "--output", metavar="FILE.png", required=True)
        return p
    _connect_option(p)
    if name == "vehicles":
        p.description = ("List the vehicles heard on the port: sysid, mode, armed, "
                         "position.")
        p.add_argument("--listen-s", type=float, default=LISTEN_S, metavar="S",
                       help=f"how long to listen (default {LISTEN_S:g} s)")
        p.add_argument("--json", action="store_true", help="print one JSON object")
        return p
    p.add_argument("--sysid", type=_sysid, default=None, metavar="N",
                   help="the vehicle to use when several send to the port (default: the "
                        "first heard)")
    if name == "upload":
        p.description = "Upload a mission file (YAML, .plan, QGC WPL 110) to the vehicle."
        p.add_argument("file")
    elif name == "download":
        p.description = "Download the vehicle's mission (YAML to stdout, or --out FILE)."
        p.add_argument("--out", metavar="FILE", help=".yaml, .plan or .waypoints")
    else:
        p.description = ("Upload a mission, set the controller, arm, start, wait until "
                         "landed and disarmed, print tracking metrics. A fleet file "
                         "(a top-level 'vehicles:' list) flies every vehicle it names.")
        p.add_argument("file")
        p.add_argument("--controller", default="0", metavar="N|LABEL",
                       help="CTRL_TYPE number, or a controller label the vehicle announces "
                            "('Controller: LABEL'; found by stepping CTRL_TYPE from 0); "
                            "default 0, the vehicle's first controller")
        p.add_argument("--plot", metavar="FILE.png", help="write paper-style plots")
        p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def run_app(args: argparse.Namespace) -> int:
    """Open the link (recording a .tlog) and run the Textual app in the foreground."""
    from gcs.files.tlog import default_tlog_path
    from gcs.link.fleet_link import FleetLink
    from gcs.ui.app import GcsApp

    missions = Path(args.missions)
    if not missions.is_dir():
        raise CliError(f"{missions}: no such folder (give --missions DIR)")
    key = signing_key(args)
    tlog = Path(args.tlog) if args.tlog else default_tlog_path(args.log_dir)
    try:
        link = FleetLink(args.connect, tlog_path=tlog, signing_key=key)
    except (OSError, ValueError) as exc:
        raise CliError(f"cannot open {args.connect}: {exc}") from None
    link.start()
    try:
        GcsApp(link, missions).run()
    finally:
        link.stop()
    print(f"telemetry log: {tlog}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run `gcs`; returns the exit code."""
    args_list = sys.argv[1:] if argv is None else list(argv)
    try:
        if args_list and args_list[0] in SUBCOMMANDS:
            name = args_list[0]
            args = sub_parser(name).parse_args(args_list[1:])
            handler = {"upload": cmd_upload, "download": cmd_download, "fly": cmd_fly,
                       "vehicles": cmd_vehicles, "plot": cmd_plot}[name]
            return handler(args)
        return run_app(app_parser().parse_args(args_list))
    except CliError as exc:
        print(f"gcs: {exc}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print("gcs: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
