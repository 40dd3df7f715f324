"""Soak: hours of simulated flight, missions back to back, with a ground station attached.

Starts `autopilot --speedup S` (MAVLink 2 signing on by default) and a `gcs.link.vehicle_link`
VehicleLink with the same key, then flies square, point_to_point and figure_eight_pid
over and over through the link (upload, AUTO, arm, wait until landed and disarmed; the
figure eight's Lissajous leg is streamed by the link in GUIDED) until --sim-hours of
simulated time have passed.  Prints (no assertions):

- the sustained speedup (simulated / wall time) against the one asked for;
- missions flown and completed, per mission;
- the autopilot's resident memory (VmRSS of /proc/PID/status) at the start, at a few
  samples and at the end;
- the autopilot's pacing and link counters from its exit line: late passes, resyncs and
  simulated time dropped, parse errors, bad signatures, unknown messages, handler errors;
- the GCS link's counters: messages, parse errors, bad signatures, loss seen.

    .venv/bin/python benchmarks/bench_soak.py [--sim-hours 2] [--speedup 100] [--no-signing]
"""

from __future__ import annotations

import argparse
import re
import secrets
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from autopilot.link.signing_key import load_signing_key  # noqa: E402
from autopilot.mission.flight_time import default_time_limit  # noqa: E402
from autopilot.mission.yaml_file import load_mission  # noqa: E402
from gcs.cli.launch import stop  # noqa: E402
from gcs.link.vehicle_link import VehicleLink  # noqa: E402

MISSIONS = ("square", "point_to_point", "figure_eight_pid")
SAMPLES = 8
COMPLETE = 5  # MISSION_STATE_COMPLETE


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_mb(pid: int) -> float:
    """Resident memory of a process (MB) from /proc/PID/status."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def vehicle_s(link: VehicleLink) -> float:
    return link.fresh_snapshot().vehicle_time_s or 0.0


def must(handle, what: str) -> None:  # noqa: ANN001 - a command/transfer handle
    if not handle.wait(10.0) or not getattr(handle, "ok", getattr(handle, "accepted", False)):
        raise RuntimeError(f"{what}: {getattr(handle, 'message', None) or handle.error}")


def fly(link: VehicleLink, mission, speedup: float) -> str | None:  # noqa: ANN001
    """Upload, AUTO, arm, wait until the mission is complete and the vehicle disarmed
    (it disarms on touchdown); None if so, else why not.

    Completion is read from MISSION_CURRENT's mission_state, streamed at 1 Hz of simulated
    time, rather than from seeing the vehicle armed: at 100x a short flight can be over
    before a lost COMMAND_ACK of the arm has been retried (1 s of wall time).
    """
    must(link.upload_mission(mission), "upload")
    if not link.wait_until(lambda: link.fresh_snapshot().mission_state != COMPLETE, 5.0):
        return "the new mission never showed in MISSION_CURRENT"
    must(link.set_mode("AUTO"), "mode AUTO")
    must(link.arm(), "arm")
    limit_wall = default_time_limit(mission) / speedup * 3.0 + 10.0

    def finished() -> bool:
        snap = link.fresh_snapshot()
        return snap.mission_state == COMPLETE and not snap.armed

    if not link.wait_until(finished, limit_wall, poll_s=0.01):
        snap = link.fresh_snapshot()
        return (f"not done after {limit_wall:.0f} s wall: armed {snap.armed}, mission state "
                f"{snap.mission_state} at item {snap.mission_seq}")
    return None


def exit_counters(log: Path) -> str:
    lines = [ln for ln in log.read_text(errors="replace").splitlines() if "stopped at" in ln]
    return lines[-1] if lines else "(no exit line)"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sim-hours", type=float, default=2.0, help="simulated hours (default 2)")
    ap.add_argument("--speedup", type=float, default=100.0, help="autopilot --speedup (100)")
    ap.add_argument("--no-signing", action="store_true", help="fly without MAVLink signing")
    args = ap.parse_args()
    target_s = args.sim_hours * 3600.0
    missions = {n: load_mission(ROOT / "missions" / f"{n}.yaml") for n in MISSIONS}
    tmp = Path(tempfile.mkdtemp(prefix="soak-"))
    log = tmp / "autopilot.log"
    port = free_port()
    cmd = [sys.executable, "-m", "autopilot.cli", "--speedup", f"{args.speedup:g}", "--out",
           f"udpout:127.0.0.1:{port}", "--params", str(tmp / "params.yaml")]
    key = None
    if not args.no_signing:
        (tmp / "key.hex").write_text(secrets.token_hex(32) + "\n")
        key = load_signing_key(tmp / "key.hex")
        cmd += ["--signing-key-file", str(tmp / "key.hex")]
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
    link = VehicleLink(f"udpin:127.0.0.1:{port}", signing_key=key)
    link.start()
    flown: Counter[str] = Counter()
    done: Counter[str] = Counter()
    samples: list[tuple[float, float, float]] = []
    try:
        if not link.wait_connected(60.0):
            raise RuntimeError(f"no vehicle heartbeat (see {log})")
        wall0, sim0 = time.monotonic(), vehicle_s(link)
        samples.append((0.0, 0.0, rss_mb(proc.pid)))
        k = 0
        while vehicle_s(link) - sim0 < target_s:
            name = MISSIONS[k % len(MISSIONS)]
            k += 1
            flown[name] += 1
            why = fly(link, missions[name], args.speedup)
            done[name] += why is None
            if why is not None:
                texts = "; ".join(link.recent_texts(30.0)[-6:])
                print(f"{name} #{flown[name]} not completed: {why} (vehicle said: {texts})",
                      flush=True)
            sim = vehicle_s(link) - sim0
            if sim >= (len(samples)) * target_s / SAMPLES:
                samples.append((sim, time.monotonic() - wall0, rss_mb(proc.pid)))
        wall, sim = time.monotonic() - wall0, vehicle_s(link) - sim0
        if samples[-1][0] < sim:
            samples.append((sim, wall, rss_mb(proc.pid)))
        gcs_stats, snap = link.link_stats, link.fresh_snapshot()
    finally:
        link.stop()
        stop(proc, 10.0)
    print(f"soak: {sim / 3600:.2f} h simulated in {wall:.1f} s wall = {sim / wall:.1f}x "
          f"sustained (asked {args.speedup:g}x), signing {'off' if key is None else 'on'}")
    print(f"missions: {sum(flown.values())} flown, {sum(done.values())} completed ("
          + ", ".join(f"{n} {done[n]}/{flown[n]}" for n in MISSIONS) + ")")
    first, last = samples[0][2], samples[-1][2]
    print(f"autopilot RSS: start {first:.1f} MB, end {last:.1f} MB ({last - first:+.1f} MB)")
    for s, w, r in samples:
        print(f"  at {s / 3600:5.2f} h simulated ({w:6.1f} s wall): {r:6.1f} MB")
    counters = exit_counters(log)
    print("autopilot exit: " + re.sub(r"^autopilot: ", "", counters))
    print(f"gcs link: {gcs_stats.messages_received} messages in, {gcs_stats.parse_errors} "
          f"parse errors, {gcs_stats.bad_signatures} bad signatures, "
          f"{gcs_stats.unsigned_received} unsigned; loss seen {snap.loss_pct:.2f} % "
          f"(last window)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
