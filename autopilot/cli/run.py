"""`autopilot [run] [options]`: the real-time MAVLink 2 vehicle, or a fleet of them in one
process (``--count N``), run until Ctrl-C or SIGTERM.

Its endpoints, parameters, link clocks, first start and fleet port rules:
``docs/running.md``.
"""

from __future__ import annotations

import signal
import sys
import time
from types import FrameType

from autopilot.cli.fleet import FleetLoop
from autopilot.cli.fleet_workers import WorkerSet, fleet_totals, split_fleet
from autopilot.cli.options import OptionError
from autopilot.cli.run_app import App, build_app
from autopilot.cli.run_options import build_parser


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
    workers: WorkerSet | None = None
    try:
        print(app.banner, flush=True)
        for warning in app.warnings:
            print(f"autopilot: {warning}", file=sys.stderr, flush=True)
        if app.workers > 1:
            workers = split_fleet(app, app.workers)
            app.loop.run(lambda: stopping["flag"], wall0=workers.wall0)
        else:
            app.loop.run(lambda: stopping["flag"])
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, old)
        if workers is not None:
            workers.stop()
        app.close()
    print(exit_summary(app, time.monotonic() - wall0, workers), file=sys.stderr, flush=True)
    return 0


def exit_summary(app: App, wall_s: float, workers: WorkerSet | None = None) -> str:
    """The line printed on exit: simulated and wall time, pacing and link counters (a
    fleet's: summed over its vehicles and workers, with its routing counters)."""
    if isinstance(app.loop, FleetLoop):
        st, ln = fleet_totals(app, workers)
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


if __name__ == "__main__":
    sys.exit(main())
