"""In-memory transports and a fake link for the ground-station tests: transports that
hand a link's packets to in-process vehicles (the real one,
``tests.support.gcs_real_vehicle.LinkVehicle``, or the scripted
``tests.support.gcs_fakes.FakeVehicle``) on the test's fake time or a live clock, one
vehicle or several on one port, and ``FakeLink``, the link surface the app uses,
recording calls (for app tests that play link events themselves)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from types import SimpleNamespace
from typing import Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.link.events import SnapshotEvent
from gcs.protocol.vehicle_state import Snapshot

R = mavlink2


class PipeVehicle(Protocol):
    """What a transport needs of an in-process vehicle: the messages it sent (decoded as
    the wire delivers them), a packet from the GCS at GCS time ``now`` (s), a step of
    its clock to ``now``, and its sysid."""

    outbox: list[R.MAVLink_message]
    sysid: int

    def deliver(self, buf: bytes, now: float) -> None: ...

    def step(self, now: float) -> None: ...


class FakeTransport:
    """UdpLinks' interface over an in-memory pipe to one vehicle; ``now`` is set by the
    test before each ``step`` so the vehicle sees the GCS's time."""

    def __init__(self, vehicle: PipeVehicle) -> None:
        self.vehicle = vehicle
        self.now = 0.0
        self.sent: list[R.MAVLink_message] = []
        self.closed = False
        self._peer_known = False
        self._mav = R.MAVLink(None, srcSystem=255, srcComponent=190)

    @property
    def peers(self) -> tuple[str, ...]:
        return ("vehicle",) if self._peer_known else ()

    def receive(self) -> list[tuple[str, R.MAVLink_message]]:
        out, self.vehicle.outbox = self.vehicle.outbox, []
        if out:
            self._peer_known = True
        return [("vehicle", m) for m in out]

    def send(self, peer: str, msg: R.MAVLink_message) -> bool:
        buf = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        self.sent.append(msg)
        self.vehicle.deliver(buf, self.now)
        return True

    def broadcast(self, msg: R.MAVLink_message) -> int:
        if not self._peer_known:
            self.sent.append(msg)  # nobody to send to, but recorded for the tests
            msg.pack(self._mav)
            return 0
        return int(self.send("vehicle", msg))

    def close(self) -> None:
        self.closed = True


class LiveTransport(FakeTransport):
    """A FakeTransport whose vehicle runs on ``clock``: each ``receive`` (the link's round,
    under the link's lock) first steps the vehicle to ``clock()``. A VehicleLink thread
    on the same clock then drives both, for app tests on the real link."""

    def __init__(self, vehicle: PipeVehicle, clock: Callable[[], float] = time.monotonic
                 ) -> None:
        super().__init__(vehicle)
        self.clock = clock

    def receive(self) -> list[tuple[str, R.MAVLink_message]]:
        self.now = self.clock()
        self.vehicle.step(self.now)
        return super().receive()


class FleetTransport:
    """UdpLinks' interface over in-memory pipes to several vehicles (different sysids),
    each its own peer ``("vehicle", sysid)``, as vehicles sending from their own
    sockets to one GCS port. ``now`` is set by the test (or ``clock`` steps the vehicles
    on each ``receive``, as LiveTransport does); ``sent`` holds (peer, message).
    Vehicles may come (``add``) and go (``remove``) while a link's thread uses it."""

    def __init__(self, vehicles: list[PipeVehicle],
                 clock: Callable[[], float] | None = None) -> None:
        self.vehicles = {("vehicle", v.sysid): v for v in vehicles}
        self.clock = clock
        self.now = 0.0
        self.sent: list[tuple[tuple[str, int], R.MAVLink_message]] = []
        self.closed = False
        self._known: list[tuple[str, int]] = []
        self._mavs = {p: R.MAVLink(None, srcSystem=255, srcComponent=190)
                      for p in self.vehicles}
        self._lock = threading.RLock()

    def add(self, vehicle: PipeVehicle) -> None:
        """Another vehicle starts sending."""
        peer = ("vehicle", vehicle.sysid)
        with self._lock:
            self.vehicles[peer] = vehicle
            self._mavs[peer] = R.MAVLink(None, srcSystem=255, srcComponent=190)

    def remove(self, vehicle: PipeVehicle) -> None:
        """A vehicle is gone (powered off): nothing more from it, nothing reaches it."""
        peer = ("vehicle", vehicle.sysid)
        with self._lock:
            del self.vehicles[peer], self._mavs[peer]
            if peer in self._known:
                self._known.remove(peer)

    @property
    def peers(self) -> tuple[tuple[str, int], ...]:
        with self._lock:
            return tuple(self._known)

    def receive(self) -> list[tuple[tuple[str, int], R.MAVLink_message]]:
        with self._lock:
            if self.clock is not None:
                self.now = self.clock()
                for v in self.vehicles.values():
                    v.step(self.now)
            out = []
            for peer, v in self.vehicles.items():
                msgs, v.outbox = v.outbox, []
                if msgs and peer not in self._known:
                    self._known.append(peer)
                out += [(peer, m) for m in msgs]
            return out

    def send(self, peer: tuple[str, int], msg: R.MAVLink_message) -> bool:
        with self._lock:
            if peer not in self.vehicles:
                return False  # gone
            mav = self._mavs[peer]
            buf = msg.pack(mav)
            mav.seq = (mav.seq + 1) % 256
            self.sent.append((peer, msg))
            self.vehicles[peer].deliver(buf, self.now)
            return True

    def broadcast(self, msg: R.MAVLink_message) -> int:
        with self._lock:
            return sum(self.send(p, msg) for p in self._known)

    def close(self) -> None:
        self.closed = True


class FakeLink:
    """The GroundLink surface the app uses, recording calls; ``emit`` plays link events
    to the app's listener as the link thread would."""

    url = "udpin:127.0.0.1:14550"
    tlog_path = None

    def __init__(self) -> None:
        self.calls: list[tuple] = []
        self.listeners: list = []
        self.table: dict = {}
        self.params = SimpleNamespace(complete=False)
        self._snapshot = Snapshot()

    def subscribe(self, listener):
        self.listeners.append(listener)
        return lambda: self.listeners.remove(listener)

    def emit(self, event) -> None:
        if isinstance(event, SnapshotEvent):
            self._snapshot = event.snapshot
        for listener in list(self.listeners):
            listener(event)

    def snapshot(self):
        return self._snapshot

    def param_table(self) -> dict:
        return dict(self.table)

    def _call(self, *call):
        self.calls.append(call)

    def arm(self):
        self._call("arm")

    def disarm(self, force: bool = False):
        self._call("disarm")

    def takeoff(self, alt_m: float = 3.0):
        self._call("takeoff", alt_m)

    def start_mission(self):
        self._call("start")

    def arm_and_start_mission(self):
        self._call("arm_and_start")

    def hold(self):
        self._call("hold")

    def land(self):
        self._call("land")

    def rtl(self):
        self._call("rtl")

    def cycle_controller(self):
        self._call("cycle_controller")

    def upload_mission(self, mission):
        self._call("upload", mission)

    def download(self):
        self._call("download")

    def clear_mission(self):
        self._call("clear")

    def fetch_params(self):
        self._call("fetch_params")

    def set_param(self, name: str, value: float):
        self._call("set_param", name, value)
