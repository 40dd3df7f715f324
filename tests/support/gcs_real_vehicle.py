"""The real vehicle for the ground-station tests, in-process: ``LinkVehicle`` is a
``tests.support.gcs_protocol_vehicle.ProtocolVehicle`` (a ``Vehicle`` behind the real
VehicleProtocol and parameter server) with what the tests read of it: the mission,
fence and rally items it stores, when it started flying its mission.
``FaultyVehicle`` adds the faults a real vehicle cannot be made to have (a fake, built on
the real one), and ``Rig`` puts a VehicleLink and one of them on one fake clock.
"""

from __future__ import annotations

from collections.abc import Mapping

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.flight import warmup
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home
from autopilot.vehicle.mission import MissionState
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle
from tests.support.gcs_fake_links import FakeTransport
from tests.support.gcs_link_rig import LinkRig, on_ground
from tests.support.gcs_protocol_vehicle import ProtocolVehicle


def ideal_vehicle(north_m: float = 0.0, east_m: float = 0.0, alt_m: float = 0.0,
                  home: Home | None = None) -> Vehicle:
    """A disarmed vehicle in STABILIZE at rest (ideal sensing, the paper plant:
    ``tests.support.gcs_link_rig.on_ground``) at ``north_m``, ``east_m`` and ``alt_m``
    above ``home`` (m; above 0 it stands on something: at rest nothing moves it)."""
    v = on_ground(home)
    v.flight.place(north_m, east_m, alt_m, 0.0)
    return v


class LinkVehicle(ProtocolVehicle):
    """The real vehicle (default: ``ideal_vehicle()``) on the clock its transport gives
    it, simulated time running ``speedup`` times faster; ``mission_starts`` are the
    simulated times (s) at which it began flying its mission (armed in AUTO, ACTIVE).

    The closed-loop kernel it flies is compiled (or loaded) here, before its clock
    starts: its simulated time follows the wall clock, so a compile at its first takeoff
    would fly tens of seconds in one step, unseen by the ground station."""

    def __init__(self, vehicle: Vehicle | None = None, speedup: float = 1.0,
                 sysid: int = 1) -> None:
        super().__init__(vehicle if vehicle is not None else ideal_vehicle(), speedup, sysid)
        flight = self.vehicle.flight
        warmup.compile_entry(flight.plant, flight.controller,
                             "run" if flight.sensing is None else "sensed")
        self.mission_starts: list[float] = []
        self._flying_mission = False

    @property
    def missions(self) -> MissionServer:
        """The vehicle's mission server: its stored mission, fence and rally items."""
        return self.proto.missions

    def stored(self, mission_type: int) -> tuple[MavItem, ...]:
        """The items stored of ``mission_type`` (0 mission, 1 fence, 2 rally)."""
        return self.proto.missions.stored[mission_type]

    @property
    def flying_mission(self) -> bool:
        """Armed in AUTO, flying its mission."""
        v = self.vehicle
        return v.armed and v.mode == Mode.AUTO and v.mission_state == MissionState.ACTIVE

    def step(self, now: float) -> None:
        super().step(now)
        self._note_start()

    def deliver(self, buf: bytes, now: float) -> None:
        super().deliver(buf, now)
        self._note_start()

    def _note_start(self) -> None:
        flying = self.flying_mission
        if flying and not self._flying_mission:
            self.mission_starts.append(self.vehicle.t_s)
        self._flying_mission = flying


class FaultyVehicle(LinkVehicle):
    """A fake: the real vehicle with faults it never has, for what the ground station
    must cope with in other vehicles.

    ``drop``: message types that never reach the GCS (a vehicle that sends no
    AUTOPILOT_VERSION; one that never tells its home: no HOME_POSITION).
    ``capabilities``: the AUTOPILOT_VERSION.capabilities it advertises instead of the
    vehicle's own (which has MISSION_FENCE and MISSION_RALLY: without them, a vehicle
    that stores no fences). ``refuse``: mission_type -> the MAV_MISSION_RESULT its
    MISSION_COUNT is answered with, the store untouched (the vehicle refuses a fence only
    when it is invalid, which the GCS checks before it sends one; here one with no room
    for it). Each transport packet carries one message, as the test transports send.
    """

    def __init__(self, vehicle: Vehicle | None = None, speedup: float = 1.0,
                 sysid: int = 1, *, drop: frozenset[str] = frozenset(),
                 capabilities: int | None = None,
                 refuse: Mapping[int, int] | None = None) -> None:
        super().__init__(vehicle, speedup, sysid)
        self.drop = set(drop)
        self.capabilities = capabilities
        self.refuse = dict(refuse or {})
        self._peek = mavlink2.MAVLink(None)

    def _queue(self, out) -> None:
        kept = []
        for dest, msg in out:
            kind = msg.get_type()
            if kind in self.drop:
                continue
            if kind == "AUTOPILOT_VERSION" and self.capabilities is not None:
                msg.capabilities = self.capabilities
            kept.append((dest, msg))
        super()._queue(kept)

    def deliver(self, buf: bytes, now: float) -> None:
        msgs = [m for m in self._peek.parse_buffer(buf) or [] if m.get_type() != "BAD_DATA"]
        refused = [m for m in msgs if m.get_type() == "MISSION_COUNT"
                   and m.mission_type in self.refuse and m.target_system in (0, self.sysid)]
        if not refused:
            super().deliver(buf, now)
            return
        assert len(msgs) == 1, "one message per packet"
        (count,) = refused
        self.received.append(count)
        self._queue([(None, self.proto.mav.mission_ack_encode(
            count.get_srcSystem(), count.get_srcComponent(), self.refuse[count.mission_type],
            count.mission_type))])


class Rig(LinkRig):
    """A VehicleLink and a real vehicle (a LinkVehicle, default ``LinkVehicle()``) over a
    FakeTransport on one fake clock (``tests.support.gcs_link_rig.LinkRig``: ``run``,
    ``until``, ``logs``); ``tmp_path``: the link's .tlog goes there."""

    def __init__(self, vehicle: LinkVehicle | None = None, tmp_path=None) -> None:
        vehicle = vehicle if vehicle is not None else LinkVehicle()
        super().__init__(vehicle, FakeTransport(vehicle), tmp_path)
