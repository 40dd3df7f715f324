"""A scripted ground station (``Gcs``) talking to one I/O-free ``VehicleProtocol`` on
simulated time, no sockets: messages packed and parsed as a link delivers them, and
helpers to pick replies, read an ACK, hover and upload the square mission."""

from __future__ import annotations

import math
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.flight.flight import Flight
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.params_table import apply_param, param_specs
from autopilot.mavlink.vehicle_protocol import BROADCAST, VehicleProtocol
from autopilot.mission.codec import mission_to_mav_items
from autopilot.mission.model import Home
from autopilot.mission.wire import item_to_message
from autopilot.mission.yaml_file import load_mission
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle

M = mavlink2
HOME = Home()
MISSIONS = Path(__file__).resolve().parents[2] / "missions"
PEER = "udp:gcs"


class Gcs:
    """A scripted ground station talking to one VehicleProtocol on simulated time."""

    def __init__(self, plant: str = "paper", link_time_scale: float = 1.0) -> None:
        self.vehicle = Vehicle(Flight(plant=plant), HOME)
        flight = self.vehicle.flight
        specs = param_specs(flight.gains, flight.controller, self.vehicle.settings)
        self.server = ParamServer(specs, on_change=self._changed)
        self.proto = VehicleProtocol(self.vehicle, self.server, unix_start_s=1.7e9,
                                     link_time_scale=link_time_scale)
        self.mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        self.parser = M.MAVLink(None)
        self.now = 0.0
        self.heard: list = []

    def _changed(self, name: str, value: float) -> None:
        apply_param(self.vehicle, name, value, self.server.values)

    def _wire(self, msg):
        """Pack and parse, as a real link would deliver it."""
        (decoded,) = self.parser.parse_buffer(msg.pack(self.mav))
        return decoded

    def send(self, name: str, *args, trusted: bool = True) -> list:
        """Send one message now; returns the replies (all to us or broadcast)."""
        msg = self._wire(getattr(self.mav, f"{name}_encode")(*args))
        out = self.proto.handle(msg, self.now, PEER, trusted)
        assert all(dest in (PEER, BROADCAST) for dest, _ in out)
        replies = [m for _, m in out]
        self.heard += replies
        return replies

    def cmd(self, command: int, *params: float, trusted: bool = True, confirmation: int = 0):
        p = list(params) + [0.0] * (7 - len(params))
        return self.send("command_long", 1, 1, command, confirmation, *p, trusted=trusted)

    def run(self, seconds: float, step_s: float = 0.05) -> list:
        """Advance simulated time, stepping and polling as the real-time loop does."""
        out = []
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = min(end, self.now + step_s)
            self.vehicle.step(self.now)
            out += [m for _, m in self.proto.poll(self.now)]
        self.heard += out
        return out

    def upload(self, items) -> int:
        replies = self.send("mission_count", 1, 1, len(items), 0)
        for it in items:
            (req,) = [m for m in replies if m.get_type().startswith("MISSION_REQUEST")]
            assert req.seq == it.seq
            msg = self._wire(item_to_message(self.mav, it, (1, 1)))
            replies = [m for _, m in self.proto.handle(msg, self.now, PEER)]
        (ack,) = [m for m in replies if m.get_type() == "MISSION_ACK"]
        return ack.type


def of(msgs: list, kind: str) -> list:
    return [m for m in msgs if m.get_type() == kind]


def ack_result(replies: list, command: int) -> int:
    (ack,) = [m for m in of(replies, "COMMAND_ACK") if m.command == command]
    assert (ack.target_system, ack.target_component) == (255, 190)
    return ack.result


def square_items():
    return mission_to_mav_items(load_mission(MISSIONS / "square.yaml"), HOME)


def hover(g: Gcs, alt: float = 2.0) -> None:
    g.cmd(M.MAV_CMD_DO_SET_MODE, 1, Mode.GUIDED)
    g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.cmd(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, alt)
    g.run(alt + 4.0)
