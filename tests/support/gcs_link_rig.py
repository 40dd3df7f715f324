"""A VehicleLink and a scripted vehicle (tests.support.gcs_fakes.FakeVehicle) on one fake
clock."""

from __future__ import annotations

from gcs.link.events import LogEvent
from gcs.link.vehicle_link import VehicleLink
from tests.support.gcs_fake_links import FakeTransport
from tests.support.gcs_fakes import FakeVehicle

MISSIONS = "missions"
"""The shipped mission files (the tests run from the project root)."""


class Rig:
    """A link and a fake vehicle on one fake clock."""

    def __init__(self, tmp_path=None, **vehicle_kw) -> None:
        self.vehicle = FakeVehicle(**vehicle_kw)
        self.transport = FakeTransport(self.vehicle)
        self.now = 0.0
        tlog = tmp_path / "t.tlog" if tmp_path is not None else None
        self.link = VehicleLink(transport=self.transport, tlog_path=tlog,
                                clock=lambda: self.now, wall_clock=lambda: 1.7e9 + self.now)
        self.events: list = []
        self.link.subscribe(self.events.append)

    def run(self, seconds: float, dt: float = 0.01) -> None:
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = round(self.now + dt, 9)
            self.transport.now = self.now
            self.vehicle.step(self.now)
            self.link.step()

    def until(self, predicate, limit_s: float = 20.0) -> None:
        """Run (fake time) until ``predicate()``; fail after ``limit_s`` of it."""
        end = self.now + limit_s
        while not predicate():
            assert self.now < end, "never happened"
            self.run(0.01)

    def logs(self) -> list[str]:
        return [e.text for e in self.events if isinstance(e, LogEvent)]

    def logs_with_levels(self) -> list[tuple[str, str]]:
        return [(e.level, e.text) for e in self.events if isinstance(e, LogEvent)]
