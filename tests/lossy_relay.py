"""A UDP relay on loopback that drops, duplicates, reorders and delays datagrams.

Test harness for lossy links: put it between a client and the autopilot.

    client  <->  side A (bound a_port)  [relay]  side B (bound b_port)  <->  vehicle

The vehicle streams to side B (``autopilot --out udpout:127.0.0.1:B``) and the relay
learns its address; the client writes to side A (``udpout:127.0.0.1:A``) or, if
``client_addr`` is given, side A sends there (a client that listens with ``udpin``).
Each direction applies, per datagram, with a seeded ``numpy`` generator: drop with
``loss``, duplicate with ``duplicate``, and a delay uniform in [0, ``max_delay_s``],
which reorders datagrams.  It runs in a thread and stops on ``close()``.
"""

from __future__ import annotations

import heapq
import select
import socket
import threading
import time
from dataclasses import dataclass

import numpy as np


@dataclass
class RelayStats:
    """Datagrams seen, dropped, duplicated and delivered, per direction."""

    to_vehicle: int = 0
    to_client: int = 0
    dropped: int = 0
    duplicated: int = 0
    delivered: int = 0


class LossyRelay:
    """Loopback relay with seeded loss, duplication, reordering and delay."""

    def __init__(self, seed: int, loss: float = 0.0, duplicate: float = 0.0,
                 max_delay_s: float = 0.0, client_addr: tuple[str, int] | None = None,
                 a_port: int = 0, b_port: int = 0) -> None:
        self.rng = np.random.default_rng(seed)
        self.loss, self.duplicate, self.max_delay_s = loss, duplicate, max_delay_s
        self.stats = RelayStats()
        self.a = self._socket(a_port)
        self.b = self._socket(b_port)
        self.client_addr = client_addr
        self.vehicle_addr: tuple[str, int] | None = None
        self._queue: list[tuple[float, int, socket.socket, bytes, str]] = []
        self._n = 0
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

    def _schedule(self, now: float, sock: socket.socket, data: bytes, to: str) -> None:
        if self.rng.random() < self.loss:
            self.stats.dropped += 1
            return
        copies = 2 if self.rng.random() < self.duplicate else 1
        if copies == 2:
            self.stats.duplicated += 1
        for _ in range(copies):
            delay = self.rng.uniform(0.0, self.max_delay_s) if self.max_delay_s > 0 else 0.0
            self._n += 1
            heapq.heappush(self._queue, (now + delay, self._n, sock, data, to))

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
                    self.stats.to_vehicle += 1
                    self._schedule(now, self.b, data, "vehicle")
                else:
                    self.vehicle_addr = addr
                    self.stats.to_client += 1
                    self._schedule(now, self.a, data, "client")
            while self._queue and self._queue[0][0] <= time.monotonic():
                _, _, sock, data, to = heapq.heappop(self._queue)
                dest = self.vehicle_addr if to == "vehicle" else self.client_addr
                if dest is None:
                    continue
                try:
                    sock.sendto(data, dest)
                    self.stats.delivered += 1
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
