"""A VehicleLink and a vehicle on one fake clock: ``VehicleRig``, the real vehicle
(``tests.support.gcs_protocol_vehicle.ProtocolVehicle``: the autopilot's Vehicle behind
its VehicleProtocol and ParamServer) over a ``Wire`` that can be cut or lose chosen
packets; ``Rig``, the scripted ``tests.support.gcs_fakes.FakeVehicle`` for what the real
vehicle never does."""

from __future__ import annotations

from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.flight.flight import Flight
from autopilot.mission.model import Home
from autopilot.vehicle.vehicle import Vehicle
from gcs.link.events import LogEvent
from gcs.link.vehicle_link import VehicleLink
from tests.support.gcs_fake_links import FakeTransport
from tests.support.gcs_fakes import FakeVehicle
from tests.support.gcs_protocol_vehicle import ProtocolVehicle

MISSIONS = "missions"
"""The shipped mission files (the tests run from the project root)."""
Message = mavlink2.MAVLink_message


class Wire(FakeTransport):
    """FakeTransport with the faults of a real link: ``up`` False cuts it both ways (the
    vehicle keeps running), ``drop_every`` n loses every n-th vehicle packet, and a
    vehicle packet any of ``drops`` says True of is lost. ``heard`` holds (GCS time s,
    message) of every vehicle packet the link was handed."""

    def __init__(self, vehicle) -> None:
        super().__init__(vehicle)
        self.up = True
        self.drop_every = 0
        self.drops: list[Callable[[Message], bool]] = []
        self.heard: list[tuple[float, Message]] = []
        self._count = 0
        self._void = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)

    def _passes(self, msg: Message) -> bool:
        self._count += 1
        if self.drop_every and self._count % self.drop_every == 0:
            return False
        return not any(drop(msg) for drop in self.drops)

    def receive(self) -> list[tuple[str, Message]]:
        got = super().receive()
        if not self.up:
            return []
        got = [(peer, m) for peer, m in got if self._passes(m)]
        self.heard += [(self.now, m) for _peer, m in got]
        return got

    def send(self, peer: str, msg: Message) -> bool:
        if self.up:
            return super().send(peer, msg)
        msg.pack(self._void)  # sent into the void: packed (for the .tlog), never delivered
        self.sent.append(msg)
        return True


def on_ground(home: Home | None = None) -> Vehicle:
    """A vehicle on the ground at ``home`` (STABILIZE, disarmed) with ideal sensing (no
    filter to run: only flight needs the closed-loop kernel)."""
    return Vehicle(Flight(plant="paper"), home or Home())


class LinkRig:
    """A link and ``vehicle`` (``outbox``, ``deliver(buf, now)``, ``step(now)``) over
    ``transport`` on one fake clock, ``now`` (s), stepped ``dt`` at a time."""

    def __init__(self, vehicle, transport: FakeTransport, tmp_path=None) -> None:
        self.vehicle = vehicle
        self.transport = transport
        self.now = 0.0
        tlog = tmp_path / "t.tlog" if tmp_path is not None else None
        self.link = VehicleLink(transport=self.transport, tlog_path=tlog,
                                clock=lambda: self.now, wall_clock=lambda: 1.7e9 + self.now)
        self.events: list = []
        self.link.subscribe(self.events.append)

    def run(self, seconds: float, dt: float = 0.01) -> None:
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.tick(dt)

    def tick(self, dt: float = 0.01) -> None:
        """One round: time on by ``dt``, the vehicle stepped, then the link."""
        self.now = round(self.now + dt, 9)
        self.transport.now = self.now
        self.vehicle.step(self.now)
        self.link.step()

    def until(self, predicate, limit_s: float = 20.0, dt: float = 0.01) -> None:
        """Run (fake time) until ``predicate()``; fail after ``limit_s`` of it."""
        end = self.now + limit_s
        while not predicate():
            assert self.now < end, "never happened"
            self.tick(dt)

    def settle(self) -> None:
        """Run until a GCS heartbeat sent from now on reaches the vehicle, and one round
        more: the pipe keeps order, so whatever the link sent before it has been
        delivered and acted on, and the vehicle's answers read by the link."""
        def gcs_heartbeats() -> int:
            return sum(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == self.link.sysid
                       for m in self.vehicle.received)

        before = gcs_heartbeats()
        self.until(lambda: gcs_heartbeats() > before, limit_s=2.0)
        self.tick()

    def connect(self) -> None:
        """Run until the link is up and what it asks at link up (CTRL_TYPE, the banner)
        has been answered and read."""
        self.until(lambda: self.link.fresh_snapshot().connected)
        self.settle()

    def logs(self) -> list[str]:
        return [e.text for e in self.events if isinstance(e, LogEvent)]

    def logs_with_levels(self) -> list[tuple[str, str]]:
        return [(e.level, e.text) for e in self.events if isinstance(e, LogEvent)]


class Rig(LinkRig):
    """A link and a scripted FakeVehicle (``vehicle_kw``: its fields) on one fake clock."""

    def __init__(self, tmp_path=None, **vehicle_kw) -> None:
        vehicle = FakeVehicle(**vehicle_kw)
        super().__init__(vehicle, FakeTransport(vehicle), tmp_path)


class VehicleRig(LinkRig):
    """A link and the real vehicle (``vehicle``: a ProtocolVehicle serving ``ap``, by
    default ``on_ground()``) over a ``Wire`` on one fake clock; the vehicle's time runs
    ``speedup`` times the GCS's."""

    def __init__(self, tmp_path=None, ap: Vehicle | None = None, speedup: float = 1.0
                 ) -> None:
        vehicle = ProtocolVehicle(ap if ap is not None else on_ground(), speedup=speedup)
        super().__init__(vehicle, Wire(vehicle), tmp_path)

    @property
    def ap(self) -> Vehicle:
        """The autopilot's vehicle being served."""
        return self.vehicle.vehicle

    def restart(self, ap: Vehicle | None = None) -> None:
        """The vehicle process starts again: a new vehicle (``on_ground()`` by default)
        on the same wire, its clock from zero, nothing stored."""
        self.vehicle = ProtocolVehicle(ap if ap is not None else on_ground(),
                                       speedup=self.vehicle.speedup)
        self.transport.vehicle = self.vehicle
