"""The real-time shell: paces simulated time against the wall clock, moves datagrams.

This is the only place of the vehicle that reads the wall clock.  Each pass of the loop:

1. advance simulated time to ``(wall - wall0) * speedup`` in whole control periods, in
   slices no longer than the fastest telemetry stream's interval (so every stream gets
   its slots), polling the protocol after each slice and sending what is due;
2. receive every pending datagram and hand each message to the protocol at the
   vehicle's present simulated time, sending the replies on the peer's own link (a
   reply the protocol addresses to everyone, such as the PARAM_VALUE answering a
   PARAM_SET, goes to the telemetry peers and to the sender);
3. wait for the next datagram (``select``) or the next pass: the next stream slot when
   slots are more than a tick apart in wall time (low speedups: streams leave on time
   with few passes), else the next ``tick_s``.

A pass that finds the simulation more than ``max_catchup_s`` (wall) behind drops the
backlog instead of racing to catch up: simulated time then falls behind the wall clock
(counted in ``stats.resyncs``, the simulated seconds given up in ``stats.dropped_sim_s``).
A pass that finds it behind by more than two pass intervals (``late_after_s``: the loop
did not keep its pace, because a pass took too long or the process was not scheduled) is
counted in ``stats.late_passes``.  The wall clock and sleep are injectable for tests.

Start-up: with a ``readiness`` (``autopilot.flight.kernel_readiness.KernelReadiness``) the
vehicle starts in BOOT (``vehicle.ready`` False: HEARTBEAT ``MAV_STATE_BOOT``, arming
refused, nothing flown) and the loop answers the link meanwhile.  The first pass runs
before the readiness worker starts, so the first HEARTBEAT always says BOOT and the
telemetry's own small kernels are compiled before a long compile holds numba's lock.
Each pass prints the worker's lines (one per kernel) on stdout; once the closed loop of
the vehicle's controller of the moment is ready (one changed while booting is requested
from the worker) the vehicle leaves BOOT, says ``Kernels ready in X s`` (a STATUSTEXT),
sends a STANDBY HEARTBEAT at once (besides its 1 Hz ones) and the console shows the
same line; if they failed, it says why and stays in BOOT.

Peers: the links are given the link clock (``link_s``: simulated time divided by the
protocol's ``link_time_scale``, i.e. wall seconds of the link at any ``--speedup``, or
plain simulated time with ``--link-timeouts sim``), so a telemetry peer expires after
10 s of the same silence the GCS-heartbeat failsafe counts, whatever the speedup.
"""

from __future__ import annotations

import math
import select
import sys
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from autopilot.link.transport import Message, UdpLinks
from autopilot.mavlink.vehicle_protocol import BROADCAST, Outgoing, VehicleProtocol
from autopilot.vehicle.events import SEVERITY_CRITICAL

if TYPE_CHECKING:
    from autopilot.flight.kernel_readiness import KernelReadiness

DEFAULT_TICK_S = 0.01
DEFAULT_MAX_CATCHUP_S = 0.25
MAX_SLICE_S = 0.05


@dataclass
class LoopStats:
    """Pacing counters of one run."""

    passes: int = 0
    slices: int = 0
    resyncs: int = 0
    dropped_sim_s: float = 0.0
    max_behind_s: float = 0.0
    late_passes: int = 0
    sent: int = 0
    received: int = 0
    handler_errors: int = 0


def next_wake_s(now: float, wall0: float, sim0: float, t_sim: float, slot_s: float,
                speedup: float, tick_s: float) -> float:
    """Wall time of the next pass: the next stream slot (every ``slot_s`` of simulated
    time, from ``t_sim``) when slots are further apart than a tick (low speedups), else
    the next tick.  ``wall0``/``sim0``: where the pacing started (wall s, simulated s)."""
    if slot_s / speedup >= tick_s:
        sim_next = (math.floor(t_sim / slot_s + 1e-6) + 1) * slot_s
        return wall0 + (sim_next - sim0) / speedup
    return wall0 + (math.floor((now - wall0) / tick_s) + 1) * tick_s


def late_after_s(slot_s: float, speedup: float, tick_s: float) -> float:
    """Wall lag (s) beyond which a pass is late: two pass intervals (tick or slot)."""
    return 2.0 * max(tick_s, slot_s / speedup)


def backlog_to_drop(stats: LoopStats, behind_s: float, speedup: float,
                    max_catchup_s: float, late_s: float) -> float:
    """Count a pass ``behind_s`` simulated seconds behind (its lag, a late pass, a
    resync) and return the simulated seconds to give up (0 within ``max_catchup_s``)."""
    stats.max_behind_s = max(stats.max_behind_s, behind_s / speedup)
    if behind_s / speedup > late_s:
        stats.late_passes += 1
    drop = behind_s - max_catchup_s * speedup
    if drop <= 0:
        return 0.0
    stats.resyncs += 1
    stats.dropped_sim_s += drop
    return drop


class RealtimeLoop:
    """Runs a ``VehicleProtocol`` over ``UdpLinks`` in (scaled) real time."""

    def __init__(self, links: UdpLinks, protocol: VehicleProtocol, speedup: float = 1.0, *,
                 tick_s: float = DEFAULT_TICK_S, max_catchup_s: float = DEFAULT_MAX_CATCHUP_S,
                 clock: Callable[[], float] = time.monotonic,
                 wait: Callable[[tuple[int, ...], float], None] | None = None,
                 readiness: KernelReadiness | None = None,
                 console: Callable[[str], None] | None = None) -> None:
        if not (math.isfinite(speedup) and speedup > 0):
            raise ValueError(f"speedup must be a positive number, got {speedup}")
        self.links = links
        self.protocol = protocol
        self.vehicle = protocol.vehicle
        self.speedup = float(speedup)
        self.tick_s = tick_s
        self.max_catchup_s = max_catchup_s
        self.clock = clock
        self.wait = wait or _select_wait
        self.stats = LoopStats()
        self.readiness = readiness
        self.console = console or _print_line
        self._boot_reported = False
        if readiness is not None:
            self.vehicle.ready = False
        self._wall0: float | None = None
        self._sim0 = 0.0

    @property
    def sim_target_s(self) -> float:
        """Where simulated time should be now by the wall clock."""
        if self._wall0 is None:
            return self.vehicle.t_s
        return self._sim0 + (self.clock() - self._wall0) * self.speedup

    def run(self, stop: Callable[[], bool]) -> None:
        """Loop until ``stop()`` returns True."""
        self._wall0 = self.clock()
        self._sim0 = self.vehicle.t_s
        fds = self.links.filenos()
        while not stop():
            self.run_pass()
            if self.readiness is not None:
                self.readiness.start()  # after the first pass (module doc); once
            now = self.clock()
            self.wait(fds, self.next_wake(now) - now)

    def next_wake(self, now: float) -> float:
        """Wall time of the next pass: the next stream slot when slots are further apart
        than a tick (low speedups), else the next tick."""
        assert self._wall0 is not None
        return next_wake_s(now, self._wall0, self._sim0, self.vehicle.t_s, self.slot_s(),
                           self.speedup, self.tick_s)

    def slot_s(self) -> float:
        """The slice (s): the fastest stream's interval, at most MAX_SLICE_S."""
        return min(MAX_SLICE_S, self.protocol.min_stream_interval_s())

    def late_after_s(self) -> float:
        """Wall lag (s) beyond which a pass is late: two pass intervals (tick or slot)."""
        return late_after_s(self.slot_s(), self.speedup, self.tick_s)

    def run_pass(self) -> None:
        """One pass: advance simulated time, then receive and answer."""
        if self._wall0 is None:
            self._wall0 = self.clock()
            self._sim0 = self.vehicle.t_s
        self.stats.passes += 1
        self.check_ready()
        self.advance(self.sim_target_s)
        self.receive()

    def check_ready(self) -> None:
        """Print the readiness worker's lines; leave BOOT once the kernels are ready."""
        r = self.readiness
        if r is None:
            return
        for line in r.take_lines():
            self.console(f"autopilot: {line}")
        said = self.leave_boot()
        if said:
            self.console(f"autopilot: {said}")

    def leave_boot(self) -> str:
        """Leave BOOT if the kernels of the vehicle's controller are ready (STATUSTEXT,
        STANDBY HEARTBEAT at once); the console line to show ('' if nothing happened).
        The fleet loop calls this per vehicle and prints each line once."""
        r = self.readiness
        if r is None or self._boot_reported:
            return ""
        controller = self.vehicle.flight.controller  # changed while booting: that one
        if r.ready_for(controller):
            self._boot_reported = True
            self.vehicle.ready = True
            seconds = r.seconds_for(controller)
            self.vehicle.say(f"Kernels ready in {seconds:.1f} s")
            heartbeat = self.protocol.telemetry.build("HEARTBEAT")
            if heartbeat is not None:  # STANDBY now, not at the next 1 Hz slot
                self.send([(BROADCAST, heartbeat)])
            return f"kernels ready in {seconds:.1f} s"
        if r.error:
            self._boot_reported = True
            self.vehicle.say(f"Kernels failed: {r.error}"[:200], SEVERITY_CRITICAL)
            return f"kernels failed: {r.error}"
        r.request(controller)
        return ""

    def advance(self, target_s: float) -> None:
        """Fly to ``target_s`` in stream-sized slices, polling and sending after each."""
        v = self.vehicle
        dt = v.flight.dt_s
        drop = backlog_to_drop(self.stats, target_s - v.t_s, self.speedup,
                               self.max_catchup_s, self.late_after_s())
        self._sim0 -= drop  # too far behind: the backlog is dropped
        target_s -= drop
        k_target = int(math.floor(target_s / dt + 1e-6))
        if not self.step_slice(k_target):
            self.send(self.protocol.poll(v.t_s))
            return
        while self.step_slice(k_target):
            pass

    def slice_k(self) -> int:
        """Control periods per slice: the fastest stream's interval, at most MAX_SLICE_S."""
        dt = self.vehicle.flight.dt_s
        return max(1, int(round(self.slot_s() / dt)))

    def step_slice(self, k_target: int) -> bool:
        """Fly one slice towards control period ``k_target`` (ending on a stream slot),
        then poll and send; False (and nothing done) if the vehicle is already there."""
        v = self.vehicle
        dt = v.flight.dt_s
        k = int(round(v.t_s / dt))
        if k >= k_target:
            return False
        slice_k = self.slice_k()
        k = min(k_target, (k // slice_k + 1) * slice_k)  # slices end on stream slots
        v.step(k * dt)
        self.stats.slices += 1
        self.send(self.protocol.poll(v.t_s))
        return True

    def link_s(self) -> float:
        """The link clock (s): simulated time / the protocol's ``link_time_scale``."""
        return self.vehicle.t_s / self.protocol.link_time_scale

    def receive(self) -> None:
        """Hand every pending message to the protocol at the vehicle's time.

        A message whose handling (or the encoding of its replies) raises is reported on
        stderr and dropped: one bad message must not stop the vehicle.
        """
        for peer, msg in self.links.receive(self.link_s()):
            self.deliver(peer, msg, self.links.trusted(msg))

    def deliver(self, peer: Hashable, msg: Message, trusted: bool) -> None:
        """Hand one message from ``peer`` to the protocol and send the replies on the
        peer's link (the fleet loop routes messages of another vehicle's link here)."""
        self.stats.received += 1
        try:
            self.send(self.protocol.handle(msg, self.vehicle.t_s, peer, trusted),
                      requester=peer)
        except Exception as exc:  # noqa: BLE001  (a server loop keeps serving)
            self.stats.handler_errors += 1
            print(f"autopilot: dropped {msg.get_type()} from {peer}: {exc!r}",
                  file=sys.stderr, flush=True)

    def send(self, out: Outgoing, requester: Hashable | None = None) -> None:
        """Send each (destination, message): BROADCAST to every telemetry peer (and to
        ``requester``, whose message these answer), else to the destination."""
        for dest, msg in out:
            if dest is BROADCAST:
                self.stats.sent += self.links.broadcast(msg, also=requester)
            else:
                try:
                    self.stats.sent += int(self.links.send(dest, msg))
                except KeyError:
                    pass  # a peer we never heard from: nothing to answer


def _print_line(line: str) -> None:
    print(line, flush=True)


def _select_wait(fds: tuple[int, ...], timeout_s: float) -> None:
    """Sleep up to ``timeout_s``, waking early when a socket has data."""
    if timeout_s <= 0:
        return
    try:
        select.select(fds, [], [], timeout_s)
    except (OSError, ValueError):  # sockets closed under us: just sleep
        time.sleep(timeout_s)
