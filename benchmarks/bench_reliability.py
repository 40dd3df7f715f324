"""Reliability figures: 300-item missions through 30 % loss, and the loop's pace under fuzz.

Prints (no assertions; the tests in tests/test_reliability.py and tests/test_fuzz.py
check the behaviour, this script measures what takes too long or depends on the
machine's speed):

1. fake time: all seeds (default 20) through the vehicle's and the GCS's protocol
   handlers at the shipped retry policy: per seed, the upload's and download's fake
   duration (link seconds), the datagrams exchanged and the losses each way;
2. the real process: the same seeds through `autopilot --link-timeouts sim` behind a
   UDP relay, the GCS at the same policy on the vehicle's link clock (wall x speedup),
   on two vehicles at once: per seed, the wall time and the losses each way;
3. fuzz: 5000 hostile datagrams at a hovering vehicle at 20x, and the simulated time
   the loop covered per wall second against the speedup asked for (the pacing figure
   that used to be a wall-clock assertion in the fuzz test).

    .venv/bin/python benchmarks/bench_reliability.py [--seeds 20] [--speedup 10]
        [--skip-process] [--skip-fuzz]
"""

from __future__ import annotations

import argparse
import math
import socket
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from autopilot.mission.codec import mav_items_to_mission, mission_to_mav_items  # noqa: E402
from autopilot.mission.model import Home  # noqa: E402
from autopilot.mission.wire import MAX_RETRIES, RETRY_INTERVAL_S  # noqa: E402
from tests.support.lossy_relay import DirectionStats, Impairment  # noqa: E402
from tests.support.mavlink_fuzz import Fuzzer  # noqa: E402
from tests.support.mission_over_loss import (  # noqa: E402
    Lane,
    lawnmower,
    run_lanes,
    upload_and_download,
)
from tests.support.piloted import Piloted, hover_at  # noqa: E402

LOSS = Impairment(loss=0.3, duplicate=0.2, max_delay_s=0.001)
HOME = Home()


def loss_text(s: DirectionStats) -> str:
    return f"{s.dropped}/{s.seen} lost ({s.dropped / max(s.seen, 1):.0%}), {s.duplicated} dup"


def fake_time(seeds: list[int]) -> None:
    print(f"1. fake time: 300 items, 30 % loss / 20 % duplication each way, "
          f"{RETRY_INTERVAL_S} s x {MAX_RETRIES} retries at both ends")
    wall0, failed = time.perf_counter(), 0
    for seed in seeds:
        mission = lawnmower(seed, home=HOME)
        items = mission_to_mav_items(mission, HOME, frame="local")
        r = upload_and_download(seed, items, LOSS)
        ok = (r.upload.error is None and r.download.error is None
              and mav_items_to_mission(r.downloaded, HOME).items == mission.items)
        failed += not ok
        print(f"   seed {seed:3d}: {'ok  ' if ok else 'FAIL'} upload {r.upload.duration_s:5.1f} s"
              f", download {r.download.duration_s:5.1f} s (link), {len(r.datagrams)} "
              f"datagrams; to vehicle {loss_text(r.to_vehicle)}; to GCS {loss_text(r.to_client)}")
    print(f"   {len(seeds) - failed}/{len(seeds)} runs ok in "
          f"{time.perf_counter() - wall0:.1f} s of wall time")


def process(seeds: list[int], speedup: float) -> None:
    print(f"2. the real process at {speedup:g}x (link seconds = simulated), two vehicles")
    with tempfile.TemporaryDirectory() as tmp:
        runs = []
        for seed in seeds:
            mission = lawnmower(seed, home=HOME)
            runs.append((seed, mission_to_mav_items(mission, HOME, frame="local"), LOSS))
        lanes = [Lane(Path(tmp) / f"lane{k}.log", speedup) for k in range(2)]
        wall0 = time.perf_counter()
        try:
            results = run_lanes(lanes, runs, 3600.0)
        finally:
            for lane in lanes:
                lane.close()
    failed = 0
    for r, (_, items, _) in zip(results, runs, strict=True):
        ok = (r.upload_error is None and r.download_error is None
              and len(r.downloaded) == len(items))
        failed += not ok
        print(f"   seed {r.seed:3d}: {'ok  ' if ok else 'FAIL'} {r.wall_s:5.1f} s wall; "
              f"to vehicle {loss_text(r.to_vehicle)}; to GCS {loss_text(r.to_client)}"
              + ("" if ok else f"; {r.upload_error or r.download_error}"))
    print(f"   {len(seeds) - failed}/{len(seeds)} runs ok in "
          f"{time.perf_counter() - wall0:.1f} s of wall time")


def fuzz(packets: int = 5000) -> None:
    print("3. fuzz: hostile datagrams at a vehicle hovering at 5 m, 20x")
    with tempfile.TemporaryDirectory() as tmp:
        v = Piloted(Path(tmp))
        try:
            hover = hover_at(v, 5.0)
            hostile = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            hostile.bind(("127.0.0.1", 0))
            target, f = v.address, Fuzzer(seed=2024)
            v.drain()
            first = last = None
            worst, sent = 0.0, 0
            while sent < packets:
                for _ in range(25):
                    hostile.sendto(f.packet(), target)
                    sent += 1
                for m in v.sync():
                    if m.get_type() == "LOCAL_POSITION_NED":
                        worst = max(worst, math.dist((m.x, m.y, m.z), hover))
                        first = first or (time.monotonic(), m.time_boot_ms)
                        last = (time.monotonic(), m.time_boot_ms)
            hostile.close()
        finally:
            v.stop()
    wall, sim = last[0] - first[0], (last[1] - first[1]) / 1000.0
    print(f"   {sent} datagrams {f.kinds} in {wall:.1f} s wall, {sim:.1f} s simulated: "
          f"pace {sim / wall:.1f}x of {v.speedup:g}x ({sim / wall / v.speedup:.2f}); "
          f"worst hover error {worst:.3f} m")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20, help="runs (seeds 0..N-1)")
    p.add_argument("--speedup", type=float, default=10.0, help="the process runs' speedup")
    p.add_argument("--skip-process", action="store_true")
    p.add_argument("--skip-fuzz", action="store_true")
    args = p.parse_args()
    seeds = list(range(args.seeds))
    fake_time(seeds)
    if not args.skip_process:
        process(seeds, args.speedup)
    if not args.skip_fuzz:
        fuzz()


if __name__ == "__main__":
    main()
