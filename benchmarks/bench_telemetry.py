"""Per-message cost of the vehicle's telemetry path, in process, on a fake clock.

One vehicle (the `autopilot` process's objects, built as `autopilot run` builds them)
hovers in GUIDED at 10 m; simulated time advances in 50 ms slices as the real-time loop
does (step, poll, send), as fast as the CPU allows, with two udpout endpoints (the
default 14550 and 14540 pair, here two loopback ports drained by nobody: the kernel drops
what overflows, sendto still runs).  Prints, for ``--sim-s`` simulated seconds:

- the whole pass: wall us per simulated second, messages sent per second, us/message;
- per stream message (``--per-message``): build, pack and broadcast costs (us), medians
  of ``--reps`` runs of ``--n`` calls each;
- with ``--profile``: the cProfile top functions of the whole pass.

    .venv/bin/python benchmarks/bench_telemetry.py [--sim-s 60] [--runs 5] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import socket
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from autopilot.cli.run_app import build_app  # noqa: E402
from autopilot.cli.run_options import build_parser  # noqa: E402
from autopilot.mavlink.vehicle_protocol import BROADCAST  # noqa: E402

SLICE_S = 0.05


def sink_port() -> tuple[socket.socket, int]:
    """A bound loopback UDP socket nobody reads (kept open so sends are not refused)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    return s, s.getsockname()[1]


def build(signing_key_file: str | None, outs: int):
    """The vehicle's app, flying (GUIDED, armed, climbing to 10 m), and its sinks."""
    sinks = [sink_port() for _ in range(outs)]
    argv = [a for _, port in sinks for a in ("--out", f"udpout:127.0.0.1:{port}")]
    argv += ["--listen", "none", "--speedup", "100"]
    if signing_key_file:
        argv += ["--signing-key-file", signing_key_file]
    args = build_parser().parse_args(argv)
    app = build_app(args, argv)
    v = app.vehicle
    v.ready = True
    v.step(0.5)
    assert v.set_mode(4, v.t_s).ok
    assert v.arm(v.t_s).ok, v.prearm_failure()
    assert v.takeoff(10.0, v.t_s).ok
    fly(app, 5.0)  # in the air, streams anchored
    return app, sinks


def fly(app, sim_s: float, clock=None) -> tuple[int, int, float]:
    """Advance ``sim_s`` as the real-time loop does; returns (messages built, datagrams
    sent, ``clock`` seconds spent in ``vehicle.step``; 0 without a clock)."""
    v, protocol, links = app.vehicle, app.protocol, app.links
    dt = v.flight.dt_s
    slice_k = int(round(SLICE_S / dt))
    k = int(round(v.t_s / dt))
    k_end = k + int(round(sim_s / dt))
    built = sent = 0
    t_step = 0.0
    while k < k_end:
        k = min(k_end, (k // slice_k + 1) * slice_k)
        if clock is None:
            v.step(k * dt)
        else:
            t0 = clock()
            v.step(k * dt)
            t_step += clock() - t0
        out = protocol.poll(v.t_s)
        built += len(out)
        for dest, msg in out:
            if dest is BROADCAST:
                sent += links.broadcast(msg)
            else:
                sent += int(links.send(dest, msg))
    return built, sent, t_step


def whole_pass(app, sim_s: float, runs: int) -> None:
    """CPU time (this process: user + system, so sendto's kernel work counts) of the
    whole pass and of ``vehicle.step`` alone; the rest is the telemetry path."""
    clock = time.process_time
    rows = []
    for _ in range(runs):
        w0, c0 = time.perf_counter(), clock()
        built, sent, t_step = fly(app, sim_s, clock)
        rows.append((clock() - c0, t_step, time.perf_counter() - w0, built, sent))
    cpu = statistics.median(r[0] for r in rows)
    step = statistics.median(r[1] for r in rows)
    wall = statistics.median(r[2] for r in rows)
    built, sent = rows[0][3], rows[0][4]
    tele = (cpu - step) / built
    print(f"one vehicle, {sim_s:g} s simulated per run, medians of {runs} runs (CPU time):")
    print(f"  whole pass {cpu / sim_s * 1e6:.0f} us CPU per simulated s ({sim_s / wall:.0f}x "
          f"wall); vehicle.step {step / sim_s * 1e6:.0f} us ({step / cpu * 100:.0f} %)")
    print(f"  telemetry path (poll + build + pack + sendto): {tele * 1e6:.2f} us per message, "
          f"{1 / tele:.0f} messages/s on one core; {built / sim_s:.0f} messages and "
          f"{sent / sim_s:.0f} datagrams per simulated s")
    print(f"  [runs, CPU s: {', '.join(f'{r[0]:.3f}' for r in rows)}; step s: "
          f"{', '.join(f'{r[1]:.3f}' for r in rows)}]")


def breakdown(app, sim_s: float) -> None:
    """Wall time per simulated second of each part of a pass (timers wrapped around the
    vehicle step, the stream scheduler, each message builder and the broadcast)."""
    acc: dict[str, float] = {}
    clock = time.process_time

    def timed(key: str, fn):
        def wrapper(*a, **kw):
            t0 = clock()
            try:
                return fn(*a, **kw)
            finally:
                acc[key] = acc.get(key, 0.0) + clock() - t0
        return wrapper

    import autopilot.flight.flight as flight_mod
    import autopilot.vehicle.core as core_mod

    v, protocol, links, telemetry = app.vehicle, app.protocol, app.links, app.protocol.telemetry
    saved = (v.step, protocol.streams.due, telemetry.build, links.broadcast, protocol.poll)
    modules = ((flight_mod, "run_closed_loop", "  step: closed-loop kernel (numba)"),
               (flight_mod, "wind_series", "  step: gusts (wind_series)"),
               (core_mod, "advance_chunk", "  step: advance_chunk (kernel, references, nav)"))
    saved_mod = [(m, name, getattr(m, name)) for m, name, _ in modules]
    for m, name, key in modules:
        setattr(m, name, timed(key, getattr(m, name)))
    v.step = timed("vehicle.step", v.step)
    protocol.streams.due = timed("streams.due", protocol.streams.due)
    telemetry.build = timed("telemetry.build", telemetry.build)
    links.broadcast = timed("links.broadcast", links.broadcast)
    protocol.poll = timed("protocol.poll (all)", protocol.poll)
    t0 = clock()
    try:
        fly(app, sim_s)
    finally:
        v.step, protocol.streams.due, telemetry.build, links.broadcast, protocol.poll = saved
        for m, name, fn in saved_mod:
            setattr(m, name, fn)
        for obj, name in ((v, "step"), (protocol.streams, "due"), (telemetry, "build"),
                          (links, "broadcast"), (protocol, "poll")):
            vars(obj).pop(name, None)
    total = clock() - t0
    acc["poll other (battery, events, params, missions)"] = (
        acc["protocol.poll (all)"] - acc["streams.due"] - acc["telemetry.build"])
    acc["loop and timers"] = total - acc["protocol.poll (all)"] - acc["vehicle.step"] \
        - acc["links.broadcast"]
    print(f"breakdown over {sim_s:g} s simulated (us per simulated s; timers add ~0.3 us "
          f"per call):")
    for key, value in sorted(acc.items(), key=lambda kv: kv[0].startswith("  ")):
        print(f"  {key:48s} {value / sim_s * 1e6:7.0f}  {value / total * 100:4.0f} %")
    print(f"  {'total':48s} {total / sim_s * 1e6:7.0f}")


def per_message(app, n: int, reps: int) -> None:
    t = app.protocol.telemetry
    links = app.links
    names = list(app.protocol.streams.names)
    print(f"per message (us), median of {reps} x {n}: build / pack once / broadcast "
          f"(pack + sendto to every peer)")
    totals = [0.0, 0.0, 0.0]
    for name in names:
        msg = t.build(name)
        if msg is None:
            continue
        mav = t.mav
        b, p, s = [], [], []
        for _ in range(reps):
            a = time.perf_counter()
            for _ in range(n):
                t.build(name)
            b.append((time.perf_counter() - a) / n * 1e6)
            a = time.perf_counter()
            for _ in range(n):
                msg.pack(mav)
            p.append((time.perf_counter() - a) / n * 1e6)
            a = time.perf_counter()
            for _ in range(n):
                links.broadcast(msg)
            s.append((time.perf_counter() - a) / n * 1e6)
        row = [statistics.median(x) for x in (b, p, s)]
        totals = [x + y for x, y in zip(totals, row, strict=True)]
        print(f"  {name:26s} {row[0]:6.1f} {row[1]:6.1f} {row[2]:6.1f}")
    print(f"  {'sum over the streams':26s} {totals[0]:6.1f} {totals[1]:6.1f} {totals[2]:6.1f}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sim-s", type=float, default=60.0, help="simulated s per run")
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--outs", type=int, default=2, help="udpout endpoints (default 2)")
    p.add_argument("--signing-key-file", default=None)
    p.add_argument("--per-message", action="store_true")
    p.add_argument("--breakdown", action="store_true", help="timers around each part")
    p.add_argument("--n", type=int, default=2000, help="calls per per-message run")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--profile", action="store_true", help="cProfile one run")
    args = p.parse_args(argv)
    app, _sinks = build(args.signing_key_file, args.outs)
    try:
        whole_pass(app, args.sim_s, args.runs)
        if args.breakdown:
            breakdown(app, args.sim_s)
        if args.per_message:
            per_message(app, args.n, args.reps)
        if args.profile:
            prof = cProfile.Profile()
            prof.enable()
            fly(app, args.sim_s)
            prof.disable()
            stats = pstats.Stats(prof)
            stats.sort_stats("tottime").print_stats(30)
    finally:
        app.links.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
