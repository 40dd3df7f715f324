"""A fleet: N vehicles' ``RealtimeLoop``s run by one loop on one clock (per worker).

``FleetLoop`` owns the pacing that a single ``RealtimeLoop`` does for itself: one wall
clock, one simulated time target ``(wall - wall0) * speedup`` for every vehicle, one
catch-up bound (a pass that finds the fleet more than ``max_catchup_s`` behind drops the
backlog for every vehicle alike, so they stay on one simulated clock), one wait.

Each pass:

1. the shared ``KernelReadiness``: its console lines are printed once; each vehicle
   leaves BOOT when its controller's closed loop is ready (``RealtimeLoop.leave_boot``),
   and the "kernels ready" line is printed once for all vehicles that became ready in
   that pass, with their sysids;
2. every vehicle advances to the target in its own stream-sized slices
   (``RealtimeLoop.step_slice``), interleaved in simulated-time order: the vehicle that
   is furthest behind steps next, so a vehicle with much work (flying, a fast stream)
   never keeps the others from their slots, and all of them stay within one slice of
   each other;
3. every vehicle's sockets are read (``UdpLinks.receive``, bounded per socket) and each
   message is routed by its ``target_system``: to that vehicle only if it is one of
   the fleet's; to every vehicle if it has none or 0 (broadcast; a ground station's
   HEARTBEAT feeds every vehicle's GCS failsafe); to the vehicle whose socket got it if
   the target is no vehicle of the fleet.  The vehicle that handles a message answers
   from its own sockets (its own sysid and sequence numbers) to the same peer key
   ``(socket_index, address)``: every vehicle has the same endpoint layout, so a
   ground station on the shared port (a ``udpout`` endpoint of every vehicle) is
   answered by whichever vehicle it addressed, whichever socket its datagram reached
   (pymavlink's ``udpin`` replies to the last address it heard from).  A peer the
   handling vehicle does not know (it wrote only to another vehicle's listen port) gets
   no direct answer from it; broadcast answers still reach the handling vehicle's
   telemetry peers.
   Copies: a sender that writes each message to every vehicle (QGroundControl sends to
   every address it has heard from) would have a routed message handled once per
   copy; a message whose bytes, from the same address, already reached another
   vehicle's socket within ``DUPLICATE_WINDOW_S`` (wall) is dropped as a copy
   (``stats.copies``).  The same bytes again on the same vehicle's socket are a real
   resend and are handled.  Datagrams from the fleet's own sockets (with the default
   ports and more than 20 vehicles an SDK port 14540+i is another vehicle's listen port
   14560+j) are dropped (``stats.own_echoes``);
   Over worker processes (``fleet_workers``: one ``FleetLoop`` each, joined by a
   ``WorkerChannel``) a message for another worker's vehicle, or for all, is handed on
   with the sysid whose socket got it; that worker checks copies and delivers it;
4. ``after_pass`` (the fleet's parameter file is flushed there, once per pass);
5. wait (``selectors``: many vehicles have more sockets than ``select`` takes) for a
   datagram or the next wake: the earliest stream slot of any vehicle when slots are
   further apart than a tick (low speedups), else the next tick.
Costs per pass: O(N) plus O(S log N) for S slices; routing is a dictionary lookup.
"""

from __future__ import annotations

import heapq
import math
import selectors
import time
from collections import deque
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

from autopilot.cli.realtime import (
    DEFAULT_MAX_CATCHUP_S,
    DEFAULT_TICK_S,
    LoopStats,
    RealtimeLoop,
    backlog_to_drop,
    late_after_s,
    next_wake_s,
)

if TYPE_CHECKING:
    from autopilot.cli.fleet_channel import WorkerChannel
    from autopilot.flight.kernel_readiness import KernelReadiness
    from autopilot.link.transport import Message

DUPLICATE_WINDOW_S = 0.5


@dataclass
class FleetStats(LoopStats):
    """Pacing counters of the fleet (slices, sent, received, handler errors: summed over
    its vehicles by ``FleetLoop.totals``) and its routing counters."""

    routed: int = 0  # messages handled by a vehicle other than the one whose socket got them
    broadcasts: int = 0  # messages without a target (or 0) handed to every vehicle
    copies: int = 0  # copies of a message already delivered through another vehicle
    own_echoes: int = 0  # datagrams from the fleet's own sockets


class FleetLoop:
    """Runs several ``RealtimeLoop`` members (one per vehicle) on one clock (module doc).

    ``members`` are built with the shared ``readiness`` (so that they start in BOOT); their
    own clocks, waits and consoles are not used.  ``wait(timeout_s)`` replaces the
    selector wait (tests); ``after_pass()`` runs after every pass.  One worker of several
    (module doc): ``remote`` joins it to the others, ``own`` are the addresses of every
    socket of the whole fleet, and ``say_readiness`` False leaves the readiness worker's
    lines to another worker.
    """

    def __init__(self, members: Sequence[RealtimeLoop], speedup: float = 1.0, *,
                 tick_s: float = DEFAULT_TICK_S, max_catchup_s: float = DEFAULT_MAX_CATCHUP_S,
                 clock: Callable[[], float] = time.monotonic,
                 wait: Callable[[float], None] | None = None,
                 readiness: KernelReadiness | None = None,
                 console: Callable[[str], None] | None = None,
                 after_pass: Callable[[], None] | None = None,
                 remote: WorkerChannel | None = None,
                 own: frozenset[Hashable] | None = None,
                 say_readiness: bool = True) -> None:
        if not members:
            raise ValueError("a fleet needs at least one vehicle")
        if not (math.isfinite(speedup) and speedup > 0):
            raise ValueError(f"speedup must be a positive number, got {speedup}")
        self.members = list(members)
        self.speedup = float(speedup)
        self.tick_s = tick_s
        self.max_catchup_s = max_catchup_s
        self.clock = clock
        self.readiness = readiness
        self.console = console or _print_line
        self.after_pass = after_pass
        self.stats = FleetStats()
        self.by_sysid: dict[int, RealtimeLoop] = {}
        for member in self.members:
            sysid = member.protocol.sysid
            if sysid in self.by_sysid:
                raise ValueError(f"two vehicles with sysid {sysid}")
            self.by_sysid[sysid] = member
        self.remote = remote
        self.say_readiness = say_readiness
        self._shared = len(self.members) > 1 or remote is not None  # copies possible
        self._booting = list(self.members) if readiness is not None else []
        self._own = own_addresses(self.members) if own is None else own
        self._seen: dict[tuple[Hashable, bytes], tuple[int, float]] = {}
        self._seen_order: deque[tuple[float, tuple[Hashable, bytes]]] = deque()
        self._selector: selectors.BaseSelector | None = None
        self._wait = wait
        self._wall0: float | None = None
        self._sim0 = 0.0

    # -- time ---------------------------------------------------------------------------

    def t_min_s(self) -> float:
        """Simulated time (s) of the vehicle furthest behind."""
        return min(m.vehicle.t_s for m in self.members)

    @property
    def sim_target_s(self) -> float:
        """Where simulated time should be now by the wall clock."""
        if self._wall0 is None:
            return self.t_min_s()
        return self._sim0 + (self.clock() - self._wall0) * self.speedup

    def slot_s(self) -> float:
        """The shortest slice (s) of any vehicle: its fastest stream, at most MAX_SLICE_S."""
        return min(m.slot_s() for m in self.members)

    def next_wake(self, now: float) -> float:
        """Wall time of the next pass: the earliest stream slot of any vehicle when slots
        are further apart than a tick (low speedups), else the next tick."""
        assert self._wall0 is not None
        return next_wake_s(now, self._wall0, self._sim0, self.t_min_s(), self.slot_s(),
                           self.speedup, self.tick_s)

    def late_after_s(self) -> float:
        """Wall lag (s) beyond which a pass is late: two pass intervals (tick or slot)."""
        return late_after_s(self.slot_s(), self.speedup, self.tick_s)

    # -- running ------------------------------------------------------------------------

    def run(self, stop: Callable[[], bool], wall0: float | None = None) -> None:
        """Loop until ``stop()`` returns True; ``wall0`` (the clock's time at which the
        fleet's simulated time started) makes several workers keep one clock."""
        self._wall0 = self.clock() if wall0 is None else wall0
        self._sim0 = self.t_min_s()
        try:
            while not stop():
                self.run_pass()
                if self.readiness is not None:
                    self.readiness.start()  # after the first pass, as RealtimeLoop; once
                now = self.clock()
                self.wait(self.next_wake(now) - now)
        finally:
            if self._selector is not None:
                self._selector.close()
                self._selector = None

    def run_pass(self) -> None:
        """One pass: readiness, advance every vehicle, receive and route, after_pass."""
        if self._wall0 is None:
            self._wall0 = self.clock()
            self._sim0 = self.t_min_s()
        self.stats.passes += 1
        self.check_ready()
        self.advance(self.sim_target_s)
        self.receive()
        if self.after_pass is not None:
            self.after_pass()

    def wait(self, timeout_s: float) -> None:
        """Sleep up to ``timeout_s``, waking early when any vehicle's socket has data."""
        if self._wait is not None:
            self._wait(timeout_s)
            return
        if timeout_s <= 0:
            return
        if self._selector is None:
            self._selector = selectors.DefaultSelector()
            fds = [fd for member in self.members for fd in member.links.filenos()]
            for fd in fds + (self.remote.filenos() if self.remote is not None else []):
                self._selector.register(fd, selectors.EVENT_READ)
        if not self._selector.get_map():
            time.sleep(timeout_s)
            return
        try:
            self._selector.select(timeout_s)
        except (OSError, ValueError):  # sockets closed under us: just sleep
            time.sleep(timeout_s)

    def check_ready(self) -> None:
        """Print the readiness worker's lines once; let each ready vehicle leave BOOT and
        print each distinct outcome once, with the sysids it concerns."""
        r = self.readiness
        if r is None:
            return
        for line in r.take_lines():
            if self.say_readiness:
                self.console(f"autopilot: {line}")
        if not self._booting:
            return
        said: dict[str, list[int]] = {}
        still: list[RealtimeLoop] = []
        for member in self._booting:
            text = member.leave_boot()
            if text:
                said.setdefault(text, []).append(member.protocol.sysid)
            else:
                still.append(member)
        self._booting = still
        for text, sysids in said.items():
            self.console(f"autopilot: {text} ({sysids_text(sysids)})")

    def advance(self, target_s: float) -> None:
        """Fly every vehicle to ``target_s``, one slice at a time, the furthest behind first."""
        drop = backlog_to_drop(self.stats, target_s - self.t_min_s(), self.speedup,
                               self.max_catchup_s, self.late_after_s())
        self._sim0 -= drop  # too far behind: the backlog is dropped, for every vehicle alike
        target_s -= drop
        heap: list[tuple[float, int]] = []
        k_targets: list[int] = []
        for i, member in enumerate(self.members):
            k_target = int(math.floor(target_s / member.vehicle.flight.dt_s + 1e-6))
            k_targets.append(k_target)
            end = _slice_end_s(member, k_target)
            if end is not None:
                heap.append((end, i))
        heapq.heapify(heap)
        stepped = [False] * len(self.members)
        while heap:  # the slice that ends first goes first: nobody runs ahead
            _end, i = heapq.heappop(heap)
            member = self.members[i]
            if member.step_slice(k_targets[i]):
                stepped[i] = True
                end = _slice_end_s(member, k_targets[i])
                if end is not None:
                    heapq.heappush(heap, (end, i))
        for member, moved in zip(self.members, stepped, strict=True):
            if not moved:  # already there: what is due now (events, replies, lists)
                member.send(member.protocol.poll(member.vehicle.t_s))

    def receive(self) -> None:
        """Read every vehicle's sockets and route each message (module doc)."""
        now = self.clock() if self._shared else 0.0
        for j, member in enumerate(self.members):
            for peer, msg in member.links.receive(member.link_s()):
                self.route(j, peer, msg, now)
        if self.remote is not None:
            for origin, peer, trusted, msg in self.remote.receive():
                self.deliver_forwarded(origin, peer, trusted, msg, now)

    def route(self, j: int, peer: Hashable, msg: Message, now: float) -> None:
        """Hand ``msg``, received on member ``j``'s socket from ``peer``, to the vehicle(s)
        it is for (module doc)."""
        addr = peer[1] if isinstance(peer, tuple) and len(peer) == 2 else peer
        if addr in self._own:
            self.stats.own_echoes += 1
            return
        member = self.members[j]
        origin = member.protocol.sysid
        if self._shared and self._copy(origin, addr, msg, now):
            self.stats.copies += 1
            return
        trusted = member.links.trusted(msg)
        target = getattr(msg, "target_system", 0)
        remote = self.remote
        if not target:
            if self._shared:
                self.stats.broadcasts += 1
            for dest in self.members:
                dest.deliver(peer, msg, trusted)
            if remote is not None:
                remote.forward(None, origin, peer, trusted, msg)
            return
        worker = remote.remote_worker(target) if remote is not None else None
        if worker is not None:
            self.stats.routed += 1
            remote.forward(worker, origin, peer, trusted, msg)
            return
        dest = self.by_sysid.get(target, member)
        if dest is not member:
            self.stats.routed += 1
        dest.deliver(peer, msg, trusted)

    def deliver_forwarded(self, origin: int, peer: Hashable, trusted: bool, msg: Message,
                          now: float) -> None:
        """A message another worker's vehicle ``origin`` received: to the vehicle here
        it targets, or to every vehicle here (no target); a copy is dropped."""
        addr = peer[1] if isinstance(peer, tuple) and len(peer) == 2 else peer
        if self._copy(origin, addr, msg, now):
            self.stats.copies += 1
            return
        target = getattr(msg, "target_system", 0)
        dest = self.by_sysid.get(target) if target else None
        for member in (self.members if not target else [dest] if dest else []):
            member.deliver(peer, msg, trusted)

    def _copy(self, origin: int, addr: Hashable, msg: Message, now: float) -> bool:
        """True if these bytes from ``addr`` reached another vehicle's socket lately
        (``origin``: the sysid of the vehicle whose socket got them)."""
        seen, order = self._seen, self._seen_order
        while order and order[0][0] < now - DUPLICATE_WINDOW_S:
            _t, old = order.popleft()
            if seen.get(old, (0, math.inf))[1] <= now - DUPLICATE_WINDOW_S:
                seen.pop(old, None)
        try:
            key = (addr, bytes(msg.get_msgbuf()))
        except (AttributeError, TypeError):
            return False
        first = seen.get(key)
        if first is not None and first[0] != origin:
            return True
        seen[key] = (origin, now)
        order.append((now, key))
        return False

    # -- counters -----------------------------------------------------------------------

    def totals(self) -> FleetStats:
        """The fleet's counters with the vehicles' slices, messages and errors summed."""
        out = FleetStats(**{f.name: getattr(self.stats, f.name) for f in fields(FleetStats)})
        for member in self.members:
            out.slices += member.stats.slices
            out.sent += member.stats.sent
            out.received += member.stats.received
            out.handler_errors += member.stats.handler_errors
        return out


def _slice_end_s(member: RealtimeLoop, k_target: int) -> float | None:
    """Where ``member``'s next slice towards ``k_target`` ends (s), None if it is there."""
    dt = member.vehicle.flight.dt_s
    k = int(round(member.vehicle.t_s / dt))
    if k >= k_target:
        return None
    slice_k = member.slice_k()
    return min(k_target, (k // slice_k + 1) * slice_k) * dt


def own_addresses(members: Sequence[RealtimeLoop]) -> frozenset[Hashable]:
    """The (ip, port) every socket of every member is bound to (fakes without sockets:
    none)."""
    out: set[Hashable] = set()
    for member in members:
        links = member.links
        endpoints = getattr(links, "endpoints", ())
        local = getattr(links, "local_address", None)
        if local is None:
            continue
        for i in range(len(endpoints)):
            try:
                out.add(tuple(local(i)))
            except OSError:
                continue
    return frozenset(out)


def sysids_text(sysids: Sequence[int]) -> str:
    """``sysid 1``, ``sysids 1-3`` (a run) or ``sysids 1, 4, 7``."""
    ids = sorted(sysids)
    if len(ids) == 1:
        return f"sysid {ids[0]}"
    if ids == list(range(ids[0], ids[-1] + 1)):
        return f"sysids {ids[0]}-{ids[-1]}"
    return "sysids " + ", ".join(str(i) for i in ids)


def _print_line(line: str) -> None:
    print(line, flush=True)
