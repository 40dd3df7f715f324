"""The datagram sockets that join the worker processes of one fleet (``fleet_workers``).

A fleet spread over W workers has a full mesh of ``AF_UNIX`` datagram socket pairs, made
before the workers are forked, so every worker can hand any other one:

- a MAVLink message one of its sockets received for a vehicle of the other worker (or
  for every vehicle: no target), with the sysid of the vehicle whose socket got it, the
  peer key it came from and whether it was trusted (signing);
- (to worker 0, the parameter file's one writer) a vehicle's parameter section;
- (to worker 0, on exit) the worker's pacing and link counters.

Items are pickled tuples, one per datagram; the sockets are non-blocking and, as UDP, a
datagram that finds a full buffer is dropped (counted in ``dropped``).
"""

from __future__ import annotations

import pickle
import socket
from collections.abc import Callable, Hashable, Mapping
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

ITEM_MESSAGE, ITEM_PARAMS, ITEM_TOTALS = "message", "params", "totals"
MAX_ITEM_BYTES = 1 << 16


def socket_mesh(workers: int) -> list[dict[int, socket.socket]]:
    """For each worker, its socket to every other worker (one pair per two workers)."""
    ends: list[dict[int, socket.socket]] = [{} for _ in range(workers)]
    for a in range(workers):
        for b in range(a + 1, workers):
            sa, sb = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
            for s in (sa, sb):
                s.setblocking(False)
                s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
            ends[a][b], ends[b][a] = sa, sb
    return ends


class WorkerChannel:
    """One worker's ends of the mesh (``socket_mesh``) and where each sysid runs.

    ``worker_of`` maps every sysid of the fleet to its worker; ``on_params(sysid,
    values)`` and ``on_totals(worker, totals)`` receive what other workers send (worker 0
    sets them).
    """

    def __init__(self, index: int, ends: Mapping[int, socket.socket],
                 worker_of: Mapping[int, int]) -> None:
        self.index = index
        self.ends = dict(ends)
        self.worker_of = dict(worker_of)
        self.on_params: Callable[[int, dict[str, float]], None] | None = None
        self.on_totals: Callable[[int, dict[str, Any]], None] | None = None
        self.dropped = 0
        self._parser = mavlink2.MAVLink(None)
        self._parser.robust_parsing = True

    def remote_worker(self, sysid: int) -> int | None:
        """The other worker that runs ``sysid``; None if it runs here or is no vehicle."""
        w = self.worker_of.get(sysid)
        return None if w is None or w == self.index else w

    def filenos(self) -> list[int]:
        return [s.fileno() for s in self.ends.values()]

    def send(self, worker: int, item: tuple[Any, ...]) -> bool:
        """Send one item to ``worker``; False if it was dropped (full buffer)."""
        try:
            self.ends[worker].send(pickle.dumps(item, protocol=pickle.HIGHEST_PROTOCOL))
        except (BlockingIOError, OSError):
            self.dropped += 1
            return False
        return True

    def forward(self, worker: int | None, origin_sysid: int, peer: Hashable, trusted: bool,
                msg: mavlink2.MAVLink_message) -> None:
        """Hand ``msg`` (as its bytes) to ``worker``, or to every other worker if None."""
        item = (ITEM_MESSAGE, origin_sysid, peer, trusted, bytes(msg.get_msgbuf()))
        for w in (self.ends if worker is None else (worker,)):
            self.send(w, item)

    def receive(self) -> list[tuple[int, Hashable, bool, mavlink2.MAVLink_message]]:
        """Messages other workers forwarded: (origin sysid, peer, trusted, message).
        Parameter sections and totals go to ``on_params`` / ``on_totals``."""
        out = []
        for w, sock in self.ends.items():
            while True:
                try:
                    data = sock.recv(MAX_ITEM_BYTES)
                except (BlockingIOError, OSError):
                    break
                item = pickle.loads(data)
                if item[0] == ITEM_MESSAGE:
                    _kind, origin, peer, trusted, raw = item
                    for msg in self._parser.parse_buffer(raw) or []:
                        if msg.get_type() != "BAD_DATA":
                            out.append((origin, peer, trusted, msg))
                elif item[0] == ITEM_PARAMS and self.on_params is not None:
                    self.on_params(item[1], item[2])
                elif item[0] == ITEM_TOTALS and self.on_totals is not None:
                    self.on_totals(w, item[1])
        return out

    def close(self) -> None:
        for s in self.ends.values():
            s.close()
