"""Pieces of the fleet's state-machine tests: a real vehicle as a fleet member on fake
links, and messages as a ground station sends them."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.cli.realtime import RealtimeLoop
from autopilot.flight.flight import Flight
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.params_table import param_specs
from autopilot.mavlink.vehicle_protocol import VehicleProtocol
from autopilot.mission.model import Home
from autopilot.vehicle.vehicle import Vehicle
from tests.support.realtime_fakes import Clock, FakeLinks

M = mavlink2
ARM = M.MAV_CMD_COMPONENT_ARM_DISARM
GCS_PEER = (0, ("127.0.0.1", 14550))
"""The peer key of a ground station on the shared port (socket 0)."""
GCS = M.MAVLink(None, srcSystem=255, srcComponent=190)


def member(sysid: int, clock: Clock, readiness=None) -> tuple[RealtimeLoop, FakeLinks]:
    """A vehicle (ideal sensing) and its protocol as a fleet member on fake links."""
    vehicle = Vehicle(Flight(), Home())
    specs = param_specs(vehicle.flight.gains, "pid", vehicle.settings, sysid=sysid)
    proto = VehicleProtocol(vehicle, ParamServer(specs, sysid=sysid), sysid=sysid)
    links = FakeLinks()
    loop = RealtimeLoop(links, proto, 1.0, clock=clock, wait=lambda fds, t: None,
                        readiness=readiness)
    return loop, links


def decoded(method: str, *args):
    """A message as a GCS sends it (packed, then parsed, as the links deliver it)."""
    msg = getattr(GCS, method)(*args)
    (out,) = M.MAVLink(None).parse_buffer(msg.pack(GCS))
    return out


def arm(target: int):
    """COMMAND_LONG ARM for ``target`` (0: every vehicle)."""
    return decoded("command_long_encode", target, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)


def acks(links: FakeLinks) -> list:
    """The COMMAND_ACKs a member sent."""
    return [m for _p, m in links.sent if m.get_type() == "COMMAND_ACK"]
