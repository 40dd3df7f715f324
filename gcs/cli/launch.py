"""`tricopter-sim`: one command for a new user. Starts the `autopilot` vehicle in the
background (its output goes to ``logs/autopilot-DATE-TIME.log``), runs the ground
station in the foreground connected to it, and stops the vehicle when the GCS exits.

    tricopter-sim [--speedup N] [--port P] [--missions DIR] [--signing-key-file FILE]
                  [-- AUTOPILOT OPTIONS]

Options after ``--`` go to the vehicle (e.g. ``-- --wind-m-s 2``).
``--signing-key-file`` gives the same MAVLink 2 signing key to the vehicle and the GCS.
"""

from __future__ import annotations

import argparse
import signal
import socket
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

DEFAULT_PORT = 14550


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def pick_port(wanted: int | None) -> int:
    """``wanted``, or 14550 if free, or any free UDP port on loopback."""
    if wanted is not None:
        return wanted
    if _port_free(DEFAULT_PORT):
        return DEFAULT_PORT
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_autopilot(port: int, speedup: float, extra: list[str], log_path: Path
                    ) -> subprocess.Popen:
    """The vehicle process, sending to udpout:127.0.0.1:PORT."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "autopilot.cli", "--speedup", f"{speedup:g}",
           "--out", f"udpout:127.0.0.1:{port}", *extra]
    with open(log_path, "ab") as log:
        return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)


def stop(proc: subprocess.Popen, timeout_s: float = 3.0) -> None:
    """Terminate a child process (SIGTERM), killing it if it does not exit in
    ``timeout_s``; the vehicle's shutdown here, and the tests' and benchmarks'."""
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _wait_for_banner(proc: subprocess.Popen, log_path: Path, timeout_s: float = 60.0
                     ) -> None:
    """Wait until the vehicle has printed its start line (or exited, or ``timeout_s``).

    The first run on a new machine compiles the numba kernels, which takes a while; the
    ground station starts once the vehicle is up.
    """
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and proc.poll() is None:
        if log_path.exists() and "autopilot:" in log_path.read_text(errors="replace"):
            return
        time.sleep(0.05)


def main(argv: list[str] | None = None) -> int:
    args_list = sys.argv[1:] if argv is None else list(argv)
    extra: list[str] = []
    if "--" in args_list:
        cut = args_list.index("--")
        args_list, extra = args_list[:cut], args_list[cut + 1:]
    p = argparse.ArgumentParser(prog="tricopter-sim", description=__doc__.split("\n\n")[0])
    p.add_argument("--speedup", type=float, default=1.0,
                   help="simulated seconds per wall second (default 1)")
    p.add_argument("--port", type=int, default=None,
                   help=f"UDP port between vehicle and GCS (default {DEFAULT_PORT} or a free one)")
    p.add_argument("--missions", default="missions", help="mission folder (default ./missions)")
    p.add_argument("--log-dir", default="logs", help="vehicle log and .tlog folder")
    p.add_argument("--signing-key-file", metavar="FILE", default=None,
                   help="MAVLink 2 signing key for both the vehicle and the GCS (one line: "
                        "64 hex digits or a passphrase)")
    args = p.parse_args(args_list)
    if not args.speedup > 0:
        print("tricopter-sim: --speedup must be > 0", file=sys.stderr)
        return 2
    signing: list[str] = []
    if args.signing_key_file is not None:
        from autopilot.link.signing_key import SigningKeyError, load_signing_key

        try:
            load_signing_key(args.signing_key_file)  # one clear error before starting
        except SigningKeyError as exc:
            print(f"tricopter-sim: --signing-key-file: {exc}", file=sys.stderr)
            return 2
        signing = ["--signing-key-file", str(Path(args.signing_key_file).resolve())]
        extra = [*signing, *extra]
    port = pick_port(args.port)
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    log_path = Path(args.log_dir) / f"autopilot-{stamp}.log"
    proc = start_autopilot(port, args.speedup, extra, log_path)
    for sig in (signal.SIGTERM, signal.SIGHUP):  # so the vehicle is stopped then too
        signal.signal(sig, lambda signum, _frame: sys.exit(128 + signum))
    try:
        _wait_for_banner(proc, log_path)
        if proc.poll() is not None:
            tail = log_path.read_text(errors="replace").strip().splitlines()[-5:]
            print(f"tricopter-sim: the vehicle exited at once (code {proc.returncode}):",
                  *tail, sep="\n  ", file=sys.stderr)
            return 1
        from gcs.cli.main import main as gcs_main

        return gcs_main(["--connect", f"udpin:127.0.0.1:{port}", "--missions", args.missions,
                         "--log-dir", args.log_dir, *signing])
    finally:
        stop(proc)
        print(f"vehicle stopped (its log: {log_path})")


if __name__ == "__main__":
    sys.exit(main())
