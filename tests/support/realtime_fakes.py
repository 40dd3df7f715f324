"""Stand-ins for what the real-time loop (``autopilot.cli.realtime.RealtimeLoop``) is
given: links that queue incoming messages and record outgoing ones, a clock the test
sets, and a kernel readiness the test switches (no compile)."""

from __future__ import annotations

from dataclasses import dataclass, field


class FakeLinks:
    """UdpLinks stand-in: queued incoming messages, recorded outgoing ones."""

    def __init__(self) -> None:
        self.incoming: list = []
        self.broadcasts: list = []
        self.sent: list = []
        self.receive_times: list = []
        self.also: list = []

    def filenos(self) -> tuple[int, ...]:
        return ()

    def receive(self, now_s: float | None = None) -> list:
        self.receive_times.append(now_s)
        out, self.incoming = self.incoming, []
        return out

    def trusted(self, msg) -> bool:
        return True

    def broadcast(self, msg, also=None) -> int:
        self.broadcasts.append(msg)
        if also is not None:
            self.also.append((also, msg))
        return 1

    def send(self, peer, msg) -> bool:
        self.sent.append((peer, msg))
        return True


class Clock:
    """A wall clock the test sets (``t``, s), for the loop's ``clock``."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@dataclass
class StandInReadiness:
    """KernelReadiness's surface for the loop, switched by the test (no compile)."""

    started_after: int | None = None
    ready: set[str] = field(default_factory=set)
    requested: list[str] = field(default_factory=list)
    error: str = ""
    lines: list[str] = field(default_factory=list)
    links: FakeLinks | None = None

    def start(self) -> None:
        if self.started_after is None:
            self.started_after = len(self.links.broadcasts)

    def ready_for(self, controller: str) -> bool:
        return controller in self.ready

    def seconds_for(self, controller: str) -> float:
        return 14.2

    def request(self, controller: str) -> None:
        if controller not in self.requested:
            self.requested.append(controller)

    def take_lines(self) -> list[str]:
        out, self.lines = self.lines, []
        return out
