"""Figures of a fleet in one process (`autopilot --count N`), over loopback UDP.

Starts ``autopilot --count N --speedup X`` with every default stream, its shared
ground-station endpoint on a port of this script's and each vehicle's SDK endpoint
(14540+i by default) on N further ports this script holds open and never reads (as an
SDK port with nobody behind it, but never someone else's socket); vehicles listen on
ephemeral ports.  The listener reads raw datagrams and decodes only the MAVLink 2
header (sysid, msgid) and, for HEARTBEAT and SYSTEM_TIME, two payload fields, with
``struct``: it keeps up with the whole fleet's telemetry.  With ``--fly`` every vehicle
is put in GUIDED, armed and sent to 10 m (COMMAND_LONGs through the shared port, routed
by target_system) before the measurement, so the closed loops fly; without it they
sit disarmed on the ground.

Prints:
- time from launch until every vehicle's first HEARTBEAT;
- over the measurement window (``--seconds`` wall, after a short settle): each
  vehicle's simulated-time ratio (SYSTEM_TIME.time_boot_ms against the wall clock of
  arrival, divided by the asked speedup: 1.000 is on pace), min / median / max, and how
  many are within 1 %; HEARTBEAT rate per vehicle in simulated Hz (min / median);
  datagrams per second received;
- the CPU of the process and its worker processes (``--workers``; cores, utime + stime
  from /proc/PID/stat over the window) and their memory (the sum of their Pss at the
  end: pages shared after the fork counted once); with ``--rss-baseline`` a 1-vehicle
  run first, and the memory per
  vehicle beyond the first.
- ``--find-max``: the largest N that holds 1x (every vehicle within 1 % and every
  HEARTBEAT rate >= 0.95 Hz over ``--seconds``), by doubling then bisecting N;
- ``--sweep-speedup``: the highest speedup ``--count`` vehicles sustain (every vehicle
  at >= 97 % of the asked speedup, as ``bench_autopilot.py`` counts "sustained");
- ``--profile``: a cProfile of the fleet process over the window only (switched on and
  off by signals), its time split into physics (closed-loop kernels and the flight
  core), vehicle logic (modes, navigator, references), telemetry (building, streams,
  protocol, packing), socket work (sendto, recvfrom, the selector) and the loop.

    .venv/bin/python benchmarks/bench_fleet.py --count 100 --seconds 60 [--fly]
        [--sensors realistic|ideal]
        [--rss-baseline] [--find-max] [--sweep-speedup] [--profile]
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks.fleet_listener import Listener, sdk_sinks  # noqa: E402
from benchmarks.fleet_profile import PROFILE_ENV, as_vehicle, print_profile  # noqa: E402

CLK_TCK = os.sysconf("SC_CLK_TCK")
MAV_STATE_STANDBY, MAV_STATE_ACTIVE = 3, 4


def process_tree(pid: int) -> list[int]:
    """``pid`` and its live children (a fleet's worker processes; not the kernel
    readiness's compile children, which are gone once the kernels are ready)."""
    out = [pid]
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == pid:
            out.append(int(stat.parent.name))
    return out


def cpu_seconds(pid: int) -> float:
    """utime + stime (s) of a process and its live children."""
    total = 0.0
    for p in process_tree(pid):
        try:
            fields_ = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields_[11]) + int(fields_[12])) / CLK_TCK
    return total


def rss_mb(pid: int) -> float:
    """Memory (MB) of a process and its live children: the sum of their proportional set
    sizes (Pss: pages shared after a fork counted once, split among the sharers)."""
    total_kb = 0
    for p in process_tree(pid):
        try:
            text = Path(f"/proc/{p}/smaps_rollup").read_text()
        except OSError:
            continue
        total_kb += sum(int(line.split()[1]) for line in text.splitlines()
                        if line.startswith("Pss:"))
    return total_kb / 1024.0 if total_kb else math.nan


@dataclass
class Result:
    count: int
    speedup: float
    first_hb_all_s: float
    flying: int
    ratios: list[float]
    hb_hz: list[float]
    cores: float
    rss_mb: float
    datagrams_s: float
    window_s: float
    missing: list[int]

    def holds(self, tol: float = 0.01, hb_min: float = 0.95) -> bool:
        """Every vehicle on pace within ``tol`` and heartbeating at >= ``hb_min`` Hz."""
        return (not self.missing and len(self.ratios) == self.count
                and min(self.ratios) >= 1.0 - tol and max(self.ratios) <= 1.0 + tol
                and min(self.hb_hz) >= hb_min)

    def lines(self) -> list[str]:
        r = sorted(self.ratios) or [math.nan]
        hb = sorted(self.hb_hz) or [math.nan]
        within = sum(abs(x - 1.0) <= 0.01 for x in self.ratios)
        return [
            f"fleet of {self.count} at {self.speedup:g}x: every HEARTBEAT heard "
            f"{self.first_hb_all_s:.2f} s after launch; {self.flying} flying",
            f"  over {self.window_s:.1f} s wall: simulated-time ratio min {r[0]:.4f} median "
            f"{statistics.median(r):.4f} max {r[-1]:.4f} ({within}/{self.count} within 1 %); "
            f"HEARTBEAT min {hb[0]:.2f} median {statistics.median(hb):.2f} Hz simulated"
            + (f"; no SYSTEM_TIME from sysids {self.missing}" if self.missing else ""),
            f"  {self.datagrams_s:.0f} datagrams/s on the shared port; process CPU "
            f"{self.cores:.2f} cores; memory (Pss) {self.rss_mb:.1f} MB",
        ]


VEHICLE_OPTIONS: list[str] = []
"""Options every launch passes on (``--sensors``), set once by ``main``."""
FLEET_OPTIONS: list[str] = []
"""Options a launch of more than one vehicle passes on (``--workers``)."""


def launch(count: int, speedup: float, gcs_port: int, sdk_base: int,
           profile_out: str | None = None) -> subprocess.Popen:
    argv = ["--speedup", f"{speedup:g}", "--out", f"udpout:127.0.0.1:{gcs_port}",
            "--listen", "udpin:127.0.0.1:0", *VEHICLE_OPTIONS]
    if count > 1:
        argv += ["--count", str(count), "--sdk-out", f"udpout:127.0.0.1:{sdk_base}",
                 *FLEET_OPTIONS]
    else:  # one vehicle: its two default-like endpoints
        argv += ["--out", f"udpout:127.0.0.1:{sdk_base}"]
    env = dict(os.environ)
    if profile_out:
        env[PROFILE_ENV] = profile_out
        cmd = [sys.executable, str(Path(__file__).resolve()), "--as-vehicle", *argv]
    else:
        cmd = [sys.executable, "-m", "autopilot.cli", *argv]
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen, timeout_s: float = 20.0) -> str:
    """SIGTERM, then wait (kill after ``timeout_s``); returns the process's stderr tail."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return (err or "").strip()


def command_packets(sysid: int, alt_m: float) -> list[bytes]:
    """GUIDED, arm, take off to ``alt_m``: COMMAND_LONGs to ``sysid`` (pymavlink here:
    a handful of packets, not the listener's hot path)."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink2

    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    out = []
    for command, params in ((176, (1, 4, 0, 0, 0, 0, 0)), (400, (1, 0, 0, 0, 0, 0, 0)),
                            (22, (0, 0, 0, math.nan, 0, 0, alt_m))):
        out.append(mav.command_long_encode(sysid, 1, command, 0, *params).pack(mav))
        mav.seq = (mav.seq + 1) % 256
    return out


def take_off(listener: Listener, sysids: list[int], timeout_s: float) -> int:
    """Wait for every vehicle in STANDBY, command them up; returns how many are ACTIVE."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and any(
            listener.seen[s].status < MAV_STATE_STANDBY for s in sysids):
        listener.pump(0.2)
    pending = {s: command_packets(s, 10.0) for s in sysids}
    while time.monotonic() < end:
        for s in sysids:
            v = listener.seen[s]
            if v.status == MAV_STATE_ACTIVE or v.addr is None:
                continue
            for packet in pending[s]:  # idempotent: resent until the vehicle flies
                listener.send(v.addr, packet)
                listener.pump(0.05)
        listener.pump(1.0)
        if all(listener.seen[s].status == MAV_STATE_ACTIVE for s in sysids):
            break
    return sum(listener.seen[s].status == MAV_STATE_ACTIVE for s in sysids)


def run(count: int, speedup: float, seconds: float, fly: bool, settle_s: float = 2.0,
        profile_out: str | None = None, quiet: bool = False) -> Result:
    """One fleet run (see the module docstring)."""
    listener = Listener()
    sdk_base, sinks = sdk_sinks(count)
    t0 = time.monotonic()
    proc = launch(count, speedup, listener.port, sdk_base, profile_out)
    err = ""
    try:
        sysids = list(range(1, count + 1))
        deadline = t0 + 180.0
        while time.monotonic() < deadline:
            listener.pump(0.2)
            if proc.poll() is not None:
                raise RuntimeError(f"autopilot exited: {stop(proc)}")
            if all(s in listener.seen and listener.seen[s].first_hb_s is not None
                   for s in sysids):
                break
        heard = [listener.seen[s].first_hb_s for s in sysids if s in listener.seen]
        if len(heard) < count or None in heard:
            raise RuntimeError(f"only {len(heard)} of {count} vehicles heard")
        first_all = max(h for h in heard if h is not None) - t0
        flying = take_off(listener, sysids, 60.0 + count * 0.5) if fly else 0
        listener.pump(settle_s)
        if profile_out:
            proc.send_signal(signal.SIGUSR1)
        listener.window = True
        w0, c0 = time.monotonic(), cpu_seconds(proc.pid)
        listener.pump(seconds)
        listener.window = False
        w1, c1 = time.monotonic(), cpu_seconds(proc.pid)
        rss = rss_mb(proc.pid)
        if profile_out:
            proc.send_signal(signal.SIGUSR2)
            listener.pump(1.0 + count * 0.02)
    finally:
        err = stop(proc)
        listener.close()
        for s in sinks:
            s.close()
    ratios, hb, missing = [], [], []
    for s in sysids:
        v = listener.seen[s]
        if len(v.sim) < 2:
            missing.append(s)
            continue
        (wa, sa), (wb, sb) = v.sim[0], v.sim[-1]
        ratios.append((sb - sa) / (wb - wa) / speedup)
        hb.append(v.heartbeats / (w1 - w0) / speedup)
    result = Result(count, speedup, first_all, flying, ratios, hb, (c1 - c0) / (w1 - w0), rss,
                    sum(listener.seen[s].packets for s in sysids) / (w1 - w0), w1 - w0, missing)
    if not quiet:
        for line in result.lines():
            print(line, flush=True)
        tail = err.splitlines()[-1:] if err else []
        for line in tail:
            print(f"  exit: {line}", flush=True)
    return result


# ---- the profile ----------------------------------------------------------------------

# ---- searches -------------------------------------------------------------------------


def find_max(start: int, seconds: float, fly: bool, limit: int = 250) -> int:
    """Largest N holding 1x: double from ``start`` until one fails, then bisect."""
    good, bad = 0, None
    n = start
    while bad is None:
        r = run(n, 1.0, seconds, fly, quiet=True)
        ok = r.holds()
        print(f"  N={n}: {'holds' if ok else 'NOT'} 1x (ratio min {min(r.ratios, default=0):.4f},"
              f" HEARTBEAT min {min(r.hb_hz, default=0):.2f} Hz, CPU {r.cores:.2f} cores)",
              flush=True)
        if ok:
            good = n
            if n >= limit:
                return n
            n = min(limit, n * 2)
        else:
            bad = n
    while bad - good > max(2, good // 10):
        n = (good + bad) // 2
        r = run(n, 1.0, seconds, fly, quiet=True)
        ok = r.holds()
        print(f"  N={n}: {'holds' if ok else 'NOT'} 1x (ratio min {min(r.ratios, default=0):.4f},"
              f" HEARTBEAT min {min(r.hb_hz, default=0):.2f} Hz, CPU {r.cores:.2f} cores)",
              flush=True)
        good, bad = (n, bad) if ok else (good, n)
    return good


SPEEDUPS = (2, 5, 10, 20, 30, 50, 75, 100, 150, 200)


def sweep_speedup(count: int, seconds: float, fly: bool) -> float:
    """Highest asked speedup ``count`` vehicles sustain (every one >= 97 % of it)."""
    best = 0.0
    for asked in SPEEDUPS:
        r = run(count, asked, seconds, fly, quiet=True)
        achieved = min(r.ratios, default=0.0) * asked
        ok = min(r.ratios, default=0.0) >= 0.97
        print(f"  {count} vehicles, asked {asked:g}x: slowest achieved {achieved:.1f}x, median "
              f"{statistics.median(r.ratios) * asked if r.ratios else 0:.1f}x, CPU "
              f"{r.cores:.2f} cores, {r.datagrams_s:.0f} datagrams/s "
              f"{'sustained' if ok else 'NOT'}", flush=True)
        if not ok:
            break
        best = asked
    return best


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["--as-vehicle"]:
        return as_vehicle(argv[1:])
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--count", type=int, default=100, help="vehicles (default 100)")
    p.add_argument("--seconds", type=float, default=60.0, help="measurement window, wall s")
    p.add_argument("--speedup", type=float, default=1.0)
    p.add_argument("--fly", action="store_true", help="GUIDED, arm, take off to 10 m first")
    p.add_argument("--sensors", default="realistic",
                   help="the vehicles' --sensors (default realistic, the vehicle's default)")
    p.add_argument("--workers", default="auto",
                   help="the fleet's worker processes (autopilot --workers; default auto)")
    p.add_argument("--rss-baseline", action="store_true",
                   help="a 1-vehicle run first: RSS per vehicle beyond the first")
    p.add_argument("--find-max", action="store_true",
                   help="largest N at 1x (runs of --search-seconds each)")
    p.add_argument("--sweep-speedup", action="store_true",
                   help="highest speedup --sweep-count vehicles sustain")
    p.add_argument("--sweep-count", type=int, default=10)
    p.add_argument("--search-seconds", type=float, default=20.0)
    p.add_argument("--profile", action="store_true",
                   help="cProfile the fleet process over the window")
    p.add_argument("--no-main", action="store_true", help="skip the main --count run")
    args = p.parse_args(argv)
    VEHICLE_OPTIONS[:] = ["--sensors", args.sensors]
    FLEET_OPTIONS[:] = ["--workers", args.workers]
    if not (args.seconds > 2 and math.isfinite(args.seconds)):
        p.error("--seconds must be > 2")
    base = None
    if args.rss_baseline:
        base = run(1, args.speedup, min(args.seconds, 10.0), args.fly)
    if not args.no_main:
        prof_path = None
        if args.profile:
            prof_path = str(Path(tempfile.mkdtemp(prefix="bench-fleet-")) / "fleet.prof")
        r = run(args.count, args.speedup, args.seconds, args.fly, profile_out=prof_path)
        if base is not None and args.count > 1:
            per = (r.rss_mb - base.rss_mb) / (args.count - 1)
            print(f"memory (Pss): 1 vehicle {base.rss_mb:.1f} MB, {args.count} vehicles "
                  f"{r.rss_mb:.1f} MB "
                  f"= {per:.2f} MB per vehicle beyond the first", flush=True)
        if prof_path and Path(prof_path).exists():
            print_profile(prof_path)
    if args.find_max:
        print(f"largest N at 1x ({args.search_seconds:g} s runs):", flush=True)
        best = find_max(args.count, args.search_seconds, args.fly)
        print(f"largest N that holds 1x: {best}", flush=True)
    if args.sweep_speedup:
        print(f"speedup sweep, {args.sweep_count} vehicles ({args.search_seconds:g} s runs):",
              flush=True)
        best = sweep_speedup(args.sweep_count, args.search_seconds, args.fly)
        print(f"highest sustained speedup with {args.sweep_count} vehicles: {best:g}x",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
