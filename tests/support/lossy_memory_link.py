"""An in-memory link carrying real MAVLink bytes with seeded loss, duplicates and random
delays (``LossyLink``), and ``run``, which pumps a ground-side mission transfer against
the vehicle's ``MissionServer`` over it until both ends are quiet."""

from __future__ import annotations

import heapq
import random

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.mission_server import MissionServer


class LossyLink:
    """Seeded in-memory link carrying real MAVLink bytes: loss, duplicates, random delays.

    Delays are mostly short, sometimes longer than the protocol timeouts, so messages
    arrive out of order and stale copies turn up after retries.
    """

    def __init__(self, seed: int, loss: float, dup: float) -> None:
        self.rng = random.Random(seed)
        self.loss, self.dup = loss, dup
        self.queue: list[tuple[float, int, str, bytes]] = []
        self.n = 0
        self.encoders = {
            "vehicle": mavlink2.MAVLink(None, srcSystem=255, srcComponent=190),  # to vehicle
            "gcs": mavlink2.MAVLink(None, srcSystem=1, srcComponent=1),
        }
        self.parsers = {"vehicle": mavlink2.MAVLink(None), "gcs": mavlink2.MAVLink(None)}

    def send(self, now: float, dest: str, msgs: list) -> None:
        for msg in msgs:
            data = msg.pack(self.encoders[dest])
            for _ in range(2 if self.rng.random() < self.dup else 1):
                if self.rng.random() < self.loss:
                    continue
                delay = self.rng.uniform(0.001, 0.2)
                if self.rng.random() < 0.05:
                    delay += self.rng.uniform(0.0, 3.0)
                heapq.heappush(self.queue, (now + delay, self.n, dest, data))
                self.n += 1

    def due(self, now: float) -> list[tuple[str, object]]:
        out = []
        while self.queue and self.queue[0][0] <= now:
            _, _, dest, data = heapq.heappop(self.queue)
            out += [(dest, m) for m in self.parsers[dest].parse_buffer(data) or []]
        return out


def run(link: LossyLink, server: MissionServer, transfer, now: float, step: float = 0.1) -> float:
    """Pump messages until the transfer ends and the link and server are quiet."""
    link.send(now, "vehicle", transfer.start(now))
    while not (transfer.done and not link.queue and not server.uploading):
        for dest, msg in link.due(now):
            if dest == "vehicle":
                link.send(now, "gcs", [m for _, m in server.handle(msg, now, "gcs-link")])
            else:
                link.send(now, "vehicle", transfer.handle(msg, now))
        link.send(now, "gcs", [m for _, m in server.poll(now)])
        link.send(now, "vehicle", transfer.poll(now))
        now = min(link.queue[0][0], now + step) if link.queue else now + step
        assert now < 5000.0, "transfer never settled"
    return now
