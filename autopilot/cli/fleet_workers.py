"""A fleet over several worker processes behind one command (``autopilot --count N
--workers W``): both cores of a two-core machine for one fleet.

Everything is built once, as for one process (``run_app.build_app``: every vehicle's
sockets bound, its parameters read), then workers 1..W-1 are forked and each keeps a
contiguous block of the vehicles (worker 0, the command's own process, the first block):

- each runs a ``FleetLoop`` over its block on the one clock (the same start time), and
  keeps only its vehicles' sockets; the ports, endpoints and routing are those of one
  process: a message one worker's socket gets for another worker's vehicle (or for all)
  is handed on through the ``WorkerChannel`` (``fleet.FleetLoop.route``);
- the parameter file keeps its one writer, worker 0: the others send it each changed
  section (``ParamSections.relay``), and it writes the file once per pass;
- worker 0 prints the kernel readiness lines; every worker says when its vehicles are
  ready, with their sysids;
- on exit (Ctrl-C, SIGTERM to the command) worker 0 stops the others, collects their
  counters and prints one summary for the fleet; a worker whose parent is gone stops.
"""

from __future__ import annotations

import math
import os
import selectors
import signal
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any

from autopilot.cli.fleet import FleetLoop, FleetStats, own_addresses
from autopilot.cli.fleet_channel import ITEM_PARAMS, ITEM_TOTALS, WorkerChannel, socket_mesh
from autopilot.link.transport import LinkStats

if TYPE_CHECKING:
    from autopilot.cli.run_app import App
    from autopilot.cli.run_vehicle import VehicleApp

STOP_TIMEOUT_S = 15.0
"""How long (s) the other workers have to stop and report once asked."""


def blocks(count: int, workers: int) -> list[range]:
    """Vehicle indices of each worker: contiguous, sizes differing by one at most."""
    edges = [round(w * count / workers) for w in range(workers + 1)]
    return [range(edges[w], edges[w + 1]) for w in range(workers)]


@dataclass
class WorkerSet:
    """Worker 0's view of the others: their pids, the channel, what they reported."""

    pids: list[int]
    channel: WorkerChannel
    wall0: float
    totals: dict[int, dict[str, Any]] = field(default_factory=dict)

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> None:
        """Ask every other worker to stop, collect its counters, reap it (kill it if it
        does not end within ``timeout_s``)."""
        for pid in self.pids:
            _signal(pid, signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        with selectors.DefaultSelector() as sel:
            for fd in self.channel.filenos():
                sel.register(fd, selectors.EVENT_READ)
            while len(self.totals) < len(self.pids) and time.monotonic() < deadline:
                sel.select(0.1)
                self.channel.receive()  # forwarded messages now have nobody to fly them
        for pid in self.pids:
            _reap(pid, deadline)
        self.channel.close()


def split_fleet(app: App, workers: int) -> WorkerSet:
    """Fork workers 1..``workers``-1 (each runs its block and exits); in this process
    ``app.loop`` becomes worker 0's loop over the first block (module doc)."""
    vehicles = app.vehicles
    parts = blocks(len(vehicles), workers)
    worker_of = {vehicles[i].sysid: w for w, part in enumerate(parts) for i in part}
    own = own_addresses([v.loop for v in vehicles])
    mesh = socket_mesh(workers)
    old = app.loop
    assert isinstance(old, FleetLoop)
    wall0 = time.monotonic()
    parent = os.getpid()
    sys.stdout.flush()
    sys.stderr.flush()
    pids: list[int] = []
    for w in range(1, workers):
        pid = os.fork()
        if pid == 0:  # a worker: never returns
            code = 1
            try:
                code = _run_worker(app, w, parts[w], mesh, worker_of, own, wall0, parent)
            except BaseException:  # noqa: BLE001 - say it, then leave as a process does
                traceback.print_exc()
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(code)
        pids.append(pid)
    channel = _keep(mesh, 0, worker_of)
    _close_others(vehicles, parts[0])
    app.loop = _worker_loop(old, [vehicles[i] for i in parts[0]], app, channel, own,
                            after_pass=old.after_pass)
    if app.store is not None:
        channel.on_params = app.store.put
    out = WorkerSet(pids, channel, wall0)
    channel.on_totals = out.totals.__setitem__
    return out


def fleet_totals(app: App, workers: WorkerSet | None) -> tuple[FleetStats, LinkStats]:
    """The fleet's pacing and link counters: this worker's loop and vehicles, and what
    the other workers reported (counts summed, the worst lag kept)."""
    assert isinstance(app.loop, FleetLoop)
    st = app.loop.totals()
    ln = link_totals([v for v in app.vehicles if v.loop in app.loop.members])
    for report in (workers.totals.values() if workers is not None else ()):
        for f in fields(FleetStats):
            mine, theirs = getattr(st, f.name), report["stats"][f.name]
            worst = f.name == "max_behind_s"
            setattr(st, f.name, max(mine, theirs) if worst else mine + theirs)
        for f in fields(LinkStats):
            setattr(ln, f.name, getattr(ln, f.name) + report["links"][f.name])
    return st, ln


def link_totals(vehicles: list[VehicleApp]) -> LinkStats:
    """``vehicles``' link counters, summed."""
    ln = LinkStats()
    for v in vehicles:
        for f in fields(LinkStats):
            setattr(ln, f.name, getattr(ln, f.name) + getattr(v.links.stats, f.name))
    return ln


def _run_worker(app: App, index: int, part: range, mesh: list, worker_of: dict,
                own: frozenset, wall0: float, parent: int) -> int:
    """Worker ``index``: fly the vehicles ``part`` until SIGTERM / SIGINT or the parent
    is gone."""
    stopping = {"flag": False}

    def on_signal(signum: int, frame: object) -> None:
        del signum, frame
        stopping["flag"] = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    channel = _keep(mesh, index, worker_of)
    _close_others(app.vehicles, part)
    mine = [app.vehicles[i] for i in part]
    if app.store is not None:
        app.store.relay = lambda sysid, values: channel.send(
            0, (ITEM_PARAMS, sysid, dict(values)))
    loop = _worker_loop(app.loop, mine, app, channel, own, say_readiness=False)
    try:
        loop.run(lambda: stopping["flag"] or os.getppid() != parent, wall0=wall0)
    finally:
        app.readiness.stop()
        report = {"stats": asdict(loop.totals()), "links": asdict(link_totals(mine))}
        channel.send(0, (ITEM_TOTALS, report))
        for v in mine:
            v.links.close()
    return 0


def _worker_loop(whole: FleetLoop, mine: list[VehicleApp], app: App,
                 channel: WorkerChannel, own: frozenset, **options: Any) -> FleetLoop:
    """One worker's loop over ``mine``: the pacing of the whole fleet's loop (``whole``,
    built by ``build_app``), the readiness, the channel and every socket's address."""
    return FleetLoop([v.loop for v in mine], whole.speedup, tick_s=whole.tick_s,
                     max_catchup_s=whole.max_catchup_s, readiness=app.readiness,
                     remote=channel, own=own, **options)


def _keep(mesh: list, index: int, worker_of: dict) -> WorkerChannel:
    """Worker ``index``'s channel; the other workers' ends closed here."""
    for w, ends in enumerate(mesh):
        if w != index:
            for sock in ends.values():
                sock.close()
    return WorkerChannel(index, mesh[index], worker_of)


def _close_others(vehicles: list[VehicleApp], mine: range) -> None:
    """Close this process's copies of the sockets of the vehicles it does not run."""
    for i, v in enumerate(vehicles):
        if i not in mine:
            v.links.close()


def _signal(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def _reap(pid: int, deadline: float) -> None:
    """Wait for ``pid`` until ``deadline`` (monotonic s), then kill it."""
    while True:
        try:
            done, _status = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            return
        if done:
            return
        if time.monotonic() >= deadline:
            _signal(pid, signal.SIGKILL)
            deadline = math.inf
        time.sleep(0.02)
