"""Seeded loss, duplication and reordering of datagrams: the pattern, and two links using it.

A ``LossPattern`` is one direction's fate of its datagrams: the n-th datagram of that
direction is dropped, delivered once or delivered twice, each copy after its own extra
delay, from four draws of a generator seeded by ``(seed, direction)``.  The draws do not
depend on earlier outcomes, so a seed names a loss pattern: the same seed over the same
datagram sequence drops and duplicates the same datagrams, and the two directions are
independent streams.

- ``FakeTimeLink``: two in-memory endpoints joined by the two patterns on a fake clock,
  for I/O-free protocol handlers fed messages and the current time (fully reproducible).
- ``LossyRelay``: a UDP relay on loopback between a client and a vehicle process.

      client  <->  side A (bound a_port)  [relay]  side B (bound b_port)  <->  vehicle

  The vehicle streams to side B (``autopilot --out udpout:127.0.0.1:B``) and the relay
  learns its address; the client writes to side A (``udpout:127.0.0.1:A``) or, if
  ``client_addr`` is given, side A sends there.  It runs in a thread until ``close()``.
  A process's datagram sequence depends on timing, so there the seed fixes the fate of
  the n-th datagram each way, not the whole run.
"""

from __future__ import annotations

import heapq
import select
import socket
import threading
import time
from dataclasses import dataclass

import numpy as np

TO_VEHICLE, TO_CLIENT = 0, 1
"""Directions (also the second half of each pattern's seed)."""


@dataclass(frozen=True)
class Impairment:
    """What a direction does to datagrams: drop probability, duplicate probability, and
    the largest extra delay of a copy (s, uniform from 0), which reorders them."""

    loss: float = 0.0
    duplicate: float = 0.0
    max_delay_s: float = 0.0

    def __post_init__(self) -> None:
        if not (0.0 <= self.loss <= 1.0 and 0.0 <= self.duplicate <= 1.0):
            raise ValueError(f"loss and duplicate must be in [0, 1]: {self}")
        if self.max_delay_s < 0.0:
            raise ValueError(f"max_delay_s must be >= 0: {self}")


LOSSLESS = Impairment()


@dataclass
class DirectionStats:
    """Datagrams seen, dropped and duplicated in one direction."""

    seen: int = 0
    dropped: int = 0
    duplicated: int = 0


class LossPattern:
    """The fate of each datagram of one direction, from ``(seed, direction)``."""

    def __init__(self, seed: int, direction: int, impairment: Impairment = LOSSLESS) -> None:
        self.seed, self.direction, self.impairment = seed, direction, impairment
        self._rng = np.random.default_rng([seed, direction])
        self.stats = DirectionStats()

    def fate(self) -> tuple[float, ...]:
        """Extra delays (s) of the copies of the next datagram; () if it is dropped."""
        imp = self.impairment
        drop, dup, d1, d2 = (float(v) for v in self._rng.random(4))  # always four draws
        self.stats.seen += 1
        if drop < imp.loss:
            self.stats.dropped += 1
            return ()
        if dup < imp.duplicate:
            self.stats.duplicated += 1
            return (d1 * imp.max_delay_s, d2 * imp.max_delay_s)
        return (d1 * imp.max_delay_s,)


def patterns(seed: int, impairment: Impairment) -> tuple[LossPattern, LossPattern]:
    """The two directions' patterns of a run (to the vehicle, to the client)."""
    return LossPattern(seed, TO_VEHICLE, impairment), LossPattern(seed, TO_CLIENT, impairment)


class FakeTimeLink:
    """Two endpoints joined by seeded lossy directions on a fake clock (s).

    ``send(direction, data, now_s)`` queues the copies of a datagram for ``latency_s``
    plus each copy's extra delay; ``receive(direction, now_s)`` returns, in arrival
    order, what has arrived at that direction's far end by ``now_s``.
    """

    def __init__(self, seed: int, impairment: Impairment, latency_s: float = 0.002) -> None:
        self.patterns = patterns(seed, impairment)
        self.latency_s = latency_s
        self._queues: tuple[list, list] = ([], [])
        self._n = 0

    def send(self, direction: int, data: bytes, now_s: float) -> None:
        for delay in self.patterns[direction].fate():
            self._n += 1
            heapq.heappush(self._queues[direction], (now_s + self.latency_s + delay, self._n,
                                                     data))

    def receive(self, direction: int, now_s: float) -> list[bytes]:
        queue, out = self._queues[direction], []
        while queue and queue[0][0] <= now_s:
            out.append(heapq.heappop(queue)[2])
        return out

    def next_arrival_s(self) -> float | None:
        """When the next queued datagram arrives (either way), or None."""
        heads = [q[0][0] for q in self._queues if q]
        return min(heads) if heads else None


class LossyRelay:
    """Loopback UDP relay applying a seeded ``LossPattern`` in each direction."""

    def __init__(self, seed: int, impairment: Impairment = LOSSLESS,
                 client_addr: tuple[str, int] | None = None, a_port: int = 0,
                 b_port: int = 0) -> None:
        self.patterns = patterns(seed, impairment)
        self.delivered = 0
        self.a = self._socket(a_port)
        self.b = self._socket(b_port)
        self.client_addr = client_addr
        self.vehicle_addr: tuple[str, int] | None = None
        self._queue: list[tuple[float, int, socket.socket, bytes, int]] = []
        self._n = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    @staticmethod
    def _socket(port: int) -> socket.socket:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        sock.bind(("127.0.0.1", port))
        return sock

    @property
    def a_port(self) -> int:
        return self.a.getsockname()[1]

    @property
    def b_port(self) -> int:
        return self.b.getsockname()[1]

    def start_pattern(self, seed: int, impairment: Impairment) -> None:
        """From the next datagram on, both directions follow the patterns of ``seed``."""
        with self._lock:
            self.patterns = patterns(seed, impairment)

    def stats(self) -> tuple[DirectionStats, DirectionStats]:
        """The current patterns' counters (to the vehicle, to the client)."""
        with self._lock:
            return self.patterns[0].stats, self.patterns[1].stats

    def _schedule(self, now: float, sock: socket.socket, data: bytes, direction: int) -> None:
        with self._lock:
            delays = self.patterns[direction].fate()
        for delay in delays:
            self._n += 1
            heapq.heappush(self._queue, (now + delay, self._n, sock, data, direction))

    def _run(self) -> None:
        while not self._stop.is_set():
            timeout = 0.01
            if self._queue:
                timeout = max(0.0, min(timeout, self._queue[0][0] - time.monotonic()))
            readable, _, _ = select.select([self.a, self.b], [], [], timeout)
            now = time.monotonic()
            for sock in readable:
                try:
                    data, addr = sock.recvfrom(65535)
                except OSError:
                    continue
                if sock is self.a:
                    if self.client_addr is None:
                        self.client_addr = addr
                    self._schedule(now, self.b, data, TO_VEHICLE)
                else:
                    self.vehicle_addr = addr
                    self._schedule(now, self.a, data, TO_CLIENT)
            while self._queue and self._queue[0][0] <= time.monotonic():
                _, _, sock, data, direction = heapq.heappop(self._queue)
                dest = self.vehicle_addr if direction == TO_VEHICLE else self.client_addr
                if dest is None:
                    continue
                try:
                    sock.sendto(data, dest)
                    self.delivered += 1
                except OSError:
                    pass

    def close(self) -> None:
        """Stop the thread and close both sockets."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.a.close()
        self.b.close()

    def __enter__(self) -> LossyRelay:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
