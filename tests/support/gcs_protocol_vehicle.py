"""The real vehicle in-process for ground-station app tests: a ``Vehicle`` behind the
real ``VehicleProtocol`` and parameter server, with the interface a FakeVehicle offers
the fake transports (``outbox``, ``deliver``, ``step``), so a VehicleLink drives it
through ``tests.support.gcs_fake_links.LiveTransport`` on the wall clock, or through a
FakeTransport on the test's fake time (``tests.support.gcs_link_rig.VehicleRig``),
simulated time running ``speedup`` times faster."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.params_table import apply_param, param_specs
from autopilot.mavlink.vehicle_protocol import VehicleProtocol
from autopilot.vehicle.vehicle import Vehicle

PEER = "gcs"


class ProtocolVehicle:
    """``vehicle`` (already built, maybe already flying) served by a VehicleProtocol;
    simulated time continues from the vehicle's own clock at the first ``step``."""

    def __init__(self, vehicle: Vehicle, speedup: float = 5.0, sysid: int = 1) -> None:
        self.vehicle = vehicle
        self.speedup = speedup
        self.sysid = sysid
        flight = vehicle.flight
        specs = param_specs(flight.gains, flight.controller, vehicle.settings, sysid=sysid)
        self.server = ParamServer(specs, sysid=sysid, on_change=self._changed)
        self.proto = VehicleProtocol(vehicle, self.server, sysid=sysid,
                                     unix_start_s=1.7e9, link_time_scale=speedup)
        self.wire = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True  # a message this dialect lacks is skipped
        self.inbound = mavlink2.MAVLink(None)
        self.outbox: list[mavlink2.MAVLink_message] = []
        self.received: list[mavlink2.MAVLink_message] = []
        self._origin: tuple[float, float] | None = None  # (wall s, simulated s) at start

    @property
    def commands(self) -> list[mavlink2.MAVLink_message]:
        """The COMMAND_LONGs received, oldest first."""
        return [m for m in self.received if m.get_type() == "COMMAND_LONG"]

    @property
    def targets(self) -> list[mavlink2.MAVLink_message]:
        """The SET_POSITION_TARGET_LOCAL_NEDs received, oldest first."""
        return [m for m in self.received if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]

    def _changed(self, name: str, value: float) -> None:
        apply_param(self.vehicle, name, value, self.server.values)

    def sim_time(self, now: float) -> float:
        """Simulated time (s) at wall time ``now``."""
        if self._origin is None:
            self._origin = (now, self.vehicle.t_s)
        wall0, sim0 = self._origin
        return sim0 + max(0.0, now - wall0) * self.speedup

    def _queue(self, out) -> None:
        """The protocol's output, packed (numbered as a link numbers it) and parsed as
        the wire would deliver it."""
        for _dest, msg in out:
            buf = msg.pack(self.wire)
            self.wire.seq = (self.wire.seq + 1) % 256
            self.outbox += [m for m in self.parser.parse_buffer(buf) or []
                            if m.get_type() != "BAD_DATA"]

    def step(self, now: float) -> None:
        """Fly to the simulated time of ``now`` and send what is due."""
        t = self.sim_time(now)
        self.vehicle.step(t)
        self._queue(self.proto.poll(t))

    def deliver(self, buf: bytes, now: float) -> None:
        """A packet from the GCS."""
        for msg in self.inbound.parse_buffer(buf) or []:
            self.received.append(msg)
            self._queue(self.proto.handle(msg, self.sim_time(now), PEER))
