"""``Piloted``: the real `autopilot` process (``tests.support.autopilot_process.Vehicle``)
with a benign ground station attached, for the end-to-end hostile-input, failsafe and
signing tests and benchmarks/bench_reliability.py.

Negative checks ("nothing answered that") need no wall-clock window: the vehicle handles
its datagrams in order and loopback keeps the order, so ``sync()`` sends a PING and
everything the earlier datagrams caused has arrived once its answer has.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.autopilot_process import Vehicle

R = mavlink2
SYNC_TIMEOUT_S = 60.0
"""Upper bound for a PING's answer (s of wall time): a hang, not a timing assumption."""
PING_RESEND_S = 5.0
"""A PING unanswered this long (s of wall time) is sent again."""


class Piloted(Vehicle):
    """``Vehicle`` plus a benign ground station: a GCS HEARTBEAT every wall second while
    ``heartbeat`` is True (as QGroundControl sends it), whatever the test waits for."""

    def __init__(self, tmp_path: Path, *extra: str, params: str = "",
                 heartbeat: bool = True, speedup: float = 20.0) -> None:
        self.heartbeat = heartbeat
        self._next_beat = 0.0
        self._ping_seq = 0
        if params:
            (tmp_path / "params.yaml").write_text(params)
        super().__init__(tmp_path, *extra, speedup=speedup)

    def beat(self) -> None:
        now = time.monotonic()
        if self.heartbeat and now >= self._next_beat and self.conn.clients:
            self.conn.mav.heartbeat_send(R.MAV_TYPE_GCS, R.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self._next_beat = now + 1.0

    def recv(self, timeout: float = 0.1):
        self.beat()
        return super().recv(timeout)

    def drain(self) -> list:
        """Every vehicle message already waiting (no blocking)."""
        self.beat()
        out = []
        while (msg := self.conn.recv_match(blocking=False)) is not None:
            if msg.get_srcSystem() == 1:
                self._note(msg)
                out.append(msg)
        return out

    @property
    def address(self) -> tuple[str, int]:
        """Where the vehicle's datagrams come from (and where it listens)."""
        (addr,) = self.conn.clients
        return addr

    def pos(self) -> tuple[float, float, float]:
        m = self.last["LOCAL_POSITION_NED"]
        return (m.x, m.y, m.z)

    def mode_armed(self) -> tuple[int, bool]:
        hb = self.wait("HEARTBEAT")
        return hb.custom_mode, bool(hb.base_mode & R.MAV_MODE_FLAG_SAFETY_ARMED)

    def param(self, name: str) -> float:
        self.conn.mav.param_request_read_send(1, 1, name.encode(), -1)
        return self.wait("PARAM_VALUE", 5.0, lambda m: m.param_id == name).param_value

    def sync(self) -> list:
        """Send a PING; return every vehicle message that arrives before its answer.

        A PING is sent again every ``PING_RESEND_S`` without an answer (a datagram the
        kernel dropped, say); the first answer to any of them ends the wait.
        """
        seqs: set[int] = set()
        out, end, resend = [], time.monotonic() + SYNC_TIMEOUT_S, 0.0
        while True:
            now = time.monotonic()
            assert now < end, (
                f"no answer to PINGs {sorted(seqs)} in {SYNC_TIMEOUT_S} s; meanwhile "
                f"{len(out)} messages: {sorted({m.get_type() for m in out})}; vehicle: "
                f"{self.stderr_text()[-1500:]}")
            if now >= resend:
                self._ping_seq += 1
                seqs.add(self._ping_seq)
                self.conn.mav.ping_send(self._ping_seq, self._ping_seq, 0, 0)
                resend = now + PING_RESEND_S
            m = self.recv(0.2)
            if m is None:
                assert self.proc.poll() is None, self.stderr_text()
                continue
            if m.get_type() == "PING" and m.seq in seqs and m.target_system == 255:
                return out
            out.append(m)

    def no_reply(self, kinds: tuple[str, ...],
                 cond: Callable[[object], bool] = lambda m: True) -> bool:
        """True if nothing of ``kinds`` (matching ``cond``) answered what was sent before
        (see ``sync``)."""
        return not any(m.get_type() in kinds and cond(m) for m in self.sync())

    def summary(self) -> dict[str, int]:
        """Counters of the exit line (call after ``stop``)."""
        line = [ln for ln in self.stderr_text().splitlines() if "stopped at" in ln][-1]
        return {k.replace(" ", "_"): int(v) for v, k in re.findall(
            r"(\d+) (late passes|parse errors|unknown|bad signatures|unsigned|"
            r"handler errors|resyncs)", line)}


def hover_at(v: Piloted, alt: float = 5.0) -> tuple[float, float, float]:
    """Take off in GUIDED to ``alt`` (m), settle 2 s (simulated); the hover position."""
    v.takeoff(alt)
    v.wait_sim(2.0)
    return v.pos()
