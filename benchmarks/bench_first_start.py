"""First start of the real-time vehicle on an empty numba cache (or a warm one).

Each run launches ``autopilot --out udpout:127.0.0.1:PORT --listen none`` at 1x with
``NUMBA_CACHE_DIR`` a fresh empty folder (``--warm``: one shared folder, filled by the
first run) and prints:
- wall time from launch to the first HEARTBEAT (and its system_status, BOOT);
- wall time to the first HEARTBEAT with system_status STANDBY (the kernels ready);
- the longest gap between HEARTBEATs (wall, s) before STANDBY: how much the compile in
  the worker thread delays the 1 Hz heartbeat;
- the vehicle's console lines per kernel (``autopilot: kernel ...``) and its ready line;
- with ``--after S``: the longest heartbeat gap over S more seconds after STANDBY (the
  baseline on this machine's load, nothing compiling in the vehicle).
Then the medians over the runs.  No assertions.  ``--background-warmup none`` is passed
(the background warm-up compiles other entries after STANDBY, outside the figures).

    .venv/bin/python benchmarks/bench_first_start.py [--runs 3] [--warm] [--plant paper]
                                                     [--controller pid] [--after S]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gcs.cli.launch import stop  # noqa: E402

TIMEOUT_S = 300.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_run(cache_dir: str, plant: str, controller: str, after_s: float = 0.0,
            compile_in: str = "process") -> dict[str, object]:
    """Launch, watch HEARTBEATs until STANDBY (and ``after_s`` more), stop; the figures
    of this run."""
    port = free_port()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    sock.settimeout(0.2)
    mav = mavlink2.MAVLink(None)
    mav.robust_parsing = True
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, PYTHONUNBUFFERED="1")
    t0 = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "autopilot.cli", "--out", f"udpout:127.0.0.1:{port}",
         "--listen", "none", "--plant", plant, "--controller", controller,
         "--background-warmup", "none", "--kernel-compile", compile_in],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    lines: list[str] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line.rstrip())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    first = first_status = ready = None
    beats: list[float] = []
    later: list[float] = []
    try:
        while time.monotonic() - t0 < TIMEOUT_S and (
                ready is None or time.monotonic() - t0 < ready + after_s):
            try:
                data = sock.recv(65535)
            except TimeoutError:
                continue
            for msg in mav.parse_buffer(data) or []:
                if msg.get_type() != "HEARTBEAT":
                    continue
                now = time.monotonic() - t0
                if ready is not None:
                    later.append(now)
                    continue
                beats.append(now)
                if first is None:
                    first, first_status = now, msg.system_status
                if msg.system_status == mavlink2.MAV_STATE_STANDBY:
                    ready = now
                    later.append(now)
    finally:
        stop(proc, 10.0)
        sock.close()
        reader.join(2.0)
    gaps = [b - a for a, b in zip(beats, beats[1:], strict=False)]
    after = [b - a for a, b in zip(later, later[1:], strict=False)]
    status = mavlink2.enums["MAV_STATE"].get(first_status)
    return {"first_s": first, "first_status": status.name if status else first_status,
            "ready_s": ready, "max_gap_s": max(gaps) if gaps else None,
            "after_gap_s": max(after) if after else None,
            "kernel_lines": [ln for ln in lines if ln.startswith("autopilot: kernel")]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--warm", action="store_true", help="one cache folder for every run")
    p.add_argument("--plant", default="paper")
    p.add_argument("--controller", default="pid")
    p.add_argument("--kernel-compile", choices=("process", "thread"), default="process",
                   help="the vehicle's --kernel-compile")
    p.add_argument("--after", type=float, default=0.0, metavar="S",
                   help="listen S s more after STANDBY (baseline heartbeat gaps)")
    args = p.parse_args(argv)
    print(f"{args.runs} runs, {args.plant} plant, {args.controller}, "
          f"--kernel-compile {args.kernel_compile}, "
          f"{'warm (shared) cache' if args.warm else 'empty cache each run'}; "
          f"load average {os.getloadavg()[0]:.2f} at start", flush=True)
    results = []
    with tempfile.TemporaryDirectory(prefix="bench-first-start-") as tmp:
        for i in range(args.runs):
            cache = tmp if args.warm else str(Path(tmp) / f"run{i}")
            r = one_run(cache, args.plant, args.controller, args.after, args.kernel_compile)
            results.append(r)
            print(f"run {i + 1}: first HEARTBEAT {r['first_s']:.2f} s ({r['first_status']}), "
                  f"STANDBY {r['ready_s']:.2f} s, longest heartbeat gap "
                  f"{r['max_gap_s']:.2f} s"
                  + (f", after STANDBY {r['after_gap_s']:.2f} s" if r["after_gap_s"] else ""),
                  flush=True)
            for line in r["kernel_lines"]:
                print(f"    {line}", flush=True)
    for key, label in (("first_s", "first HEARTBEAT"), ("ready_s", "STANDBY"),
                       ("max_gap_s", "longest heartbeat gap before STANDBY"),
                       ("after_gap_s", "longest heartbeat gap after STANDBY")):
        vals = [r[key] for r in results if r[key] is not None]
        if vals:
            print(f"median {label}: {statistics.median(vals):.2f} s "
                  f"(min {min(vals):.2f}, max {max(vals):.2f})", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
