"""The fleet benchmark's ``--profile``: the fleet process run under cProfile over the
measurement window only, and its own time split into buckets (physics, vehicle logic,
telemetry, transport, loop)."""

from __future__ import annotations

import cProfile
import os
import pstats
import signal

from autopilot.cli import main

PROFILE_ENV = "BENCH_FLEET_PROFILE"

BUCKETS = (  # (bucket, substrings of a function's file or name), first match wins
    ("socket", ("sendto", "recvfrom", "select", "selectors.py", "method 'poll'", "epoll")),
    ("physics (closed loop, flight core)", ("autopilot/flight/closed_loop.py",
                                            "autopilot/flight/stepping.py",
                                            "autopilot/flight/flight.py", "/sim/",
                                            "autopilot/control/", "numba", "run_entry")),
    ("vehicle logic (modes, navigator, references)", ("autopilot/vehicle/",
                                                      "autopilot/flight/")),
    ("telemetry (build, streams, protocol, packing)", ("autopilot/mavlink/", "pymavlink",
                                                       "autopilot/link/framing.py",
                                                       "autopilot/mission/geo.py",
                                                       "_struct", "fastcrc", "hashlib")),
    ("transport (send path, peers)", ("autopilot/link/",)),
    ("loop (fleet pacing, realtime)", ("autopilot/cli/",)),
)


def profile_split(path: str) -> list[tuple[str, float]]:
    """Own time (tottime) of the profile, summed per bucket; the rest is 'other'."""
    stats = pstats.Stats(path)
    totals: dict[str, float] = {}
    for (filename, _line, name), (_cc, _nc, tottime, _ct, _callers) in stats.stats.items():
        key = f"{filename}:{name}"
        bucket = next((b for b, needles in BUCKETS if any(n in key for n in needles)),
                      "other (numpy, builtins, ...)")
        totals[bucket] = totals.get(bucket, 0.0) + tottime
    return sorted(totals.items(), key=lambda kv: -kv[1])


def print_profile(path: str, top: int = 25) -> None:
    split = profile_split(path)
    total = sum(v for _, v in split)
    print(f"profile of the fleet process over the window ({total:.2f} s of profiled own time):")
    for bucket, value in split:
        print(f"  {bucket:48s} {value:7.2f} s  {value / total * 100:5.1f} %")
    stats = pstats.Stats(path)
    stats.sort_stats("tottime").print_stats(top)


def as_vehicle(argv: list[str]) -> int:
    """Run `autopilot` here with cProfile switched on by SIGUSR1 and off (and written to
    $BENCH_FLEET_PROFILE) by SIGUSR2: only the window is profiled."""
    out = os.environ[PROFILE_ENV]
    prof = cProfile.Profile()

    def on(signum, frame) -> None:
        prof.enable()

    def off(signum, frame) -> None:
        prof.disable()
        prof.dump_stats(out)

    signal.signal(signal.SIGUSR1, on)
    signal.signal(signal.SIGUSR2, off)
    return main(argv)
