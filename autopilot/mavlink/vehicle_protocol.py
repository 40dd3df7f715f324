"""The vehicle's MAVLink side, I/O-free: decoded messages in, messages to send out.

``VehicleProtocol.handle(msg, now_s, peer, trusted)`` acts on one decoded message at
simulated time ``now_s`` and returns ``(destination, message)`` pairs, where the
destination is the peer the request came from or ``BROADCAST``.  ``poll(now_s)``
returns what is due without a request: telemetry streams (``StreamScheduler``, on the
vehicle's simulated clock), STATUSTEXT and MISSION_ITEM_REACHED events, MISSION_CURRENT
on change, paced PARAM_VALUEs of a list request and mission-upload retries.  The caller
steps the vehicle (``vehicle.step(now_s)``) before polling.

Dispatch:
- HEARTBEAT from a ground station (type GCS) feeds the GCS failsafe.
- PARAM_* -> ``ParamServer`` (PARAM_VALUE broadcast, PARAM_ERROR to the requester).
- MISSION_* -> ``MissionServer``; a committed fence or rally upload (or clear) goes to
  the vehicle (``set_fence``, ``set_rally``); a committed mission upload or clear is
  decoded into a plan for the vehicle by ``MissionBridge``, which also numbers the
  vehicle's progress in seqs (MISSION_CURRENT, MISSION_ITEM_REACHED).
  MISSION_ITEM(_INT) with current = 2 (guided "go to", as MAVProxy's ``guided`` and
  older QGroundControl send it) or 3 (altitude change) moves the vehicle in GUIDED and
  is answered with MISSION_ACK.  MISSION_SET_CURRENT is answered with MISSION_CURRENT.
- COMMAND_LONG / COMMAND_INT -> ``CommandHandler`` (COMMAND_ACK to the sender).
- SET_MODE (answered like ArduPilot with COMMAND_ACK for command 11).
- SET_POSITION_TARGET_LOCAL_NED (frames 1, 7, 8, 9) and SET_POSITION_TARGET_GLOBAL_INT
  (frames 0/5 AMSL, 3/6 relative): type_mask honoured per group (position, velocity,
  acceleration, yaw, yaw rate: a group is used only if none of its bits is set).
- TIMESYNC, PING, FILE_TRANSFER_PROTOCOL (NAK) -> ``misc_handlers``.
- REQUEST_DATA_STREAM is ignored: stream rates are per vehicle, set with
  MAV_CMD_SET_MESSAGE_INTERVAL.
Untrusted messages (signing on, unsigned) change nothing: reads are answered, state
changes refused (COMMAND_ACK DENIED, MISSION_ACK DENIED, PARAM_ERROR) or ignored.

Link clock: the mission-transfer retries and the PARAM_VALUE list pacing run on
simulated time divided by ``link_time_scale`` (the real-time shell passes the speedup),
as do the vehicle's GCS-heartbeat and guided-target timeouts: the peers run on the wall
clock.  Streams and everything the vehicle flies stay on simulated time.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping
from typing import Final

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.commands import CommandHandler
from autopilot.mavlink.misc_handlers import handle_misc
from autopilot.mavlink.mission_bridge import MissionBridge
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.streams import DEFAULT_STREAM_HZ, StreamScheduler
from autopilot.mavlink.telemetry import Telemetry
from autopilot.mission.geo import global_to_local
from autopilot.mission.wire import FENCE, RALLY, decode_item
from autopilot.vehicle.events import SEVERITY_WARNING
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle

Message = mavlink2.MAVLink_message
BROADCAST: Final = None
"""Destination meaning every peer."""
Outgoing = list[tuple[Hashable | None, Message]]

MISSION_TYPES = frozenset({"MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT",
                           "MISSION_REQUEST_LIST", "MISSION_REQUEST", "MISSION_REQUEST_INT",
                           "MISSION_ACK", "MISSION_CLEAR_ALL"})
PARAM_TYPES = ParamServer.HANDLED_TYPES
TARGET_TYPES = frozenset({"SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"})
WARN_INTERVAL_S = 5.0

POS_IGNORE = 0b111
VEL_IGNORE = 0b111 << 3
ACC_IGNORE = 0b111 << 6
YAW_IGNORE = 1 << 10
YAW_RATE_IGNORE = 1 << 11
LOCAL_FRAMES = {mavlink2.MAV_FRAME_LOCAL_NED, mavlink2.MAV_FRAME_LOCAL_OFFSET_NED,
                mavlink2.MAV_FRAME_BODY_NED, mavlink2.MAV_FRAME_BODY_OFFSET_NED}
OFFSET_FRAMES = {mavlink2.MAV_FRAME_LOCAL_OFFSET_NED, mavlink2.MAV_FRAME_BODY_OFFSET_NED}
BODY_FRAMES = {mavlink2.MAV_FRAME_BODY_NED, mavlink2.MAV_FRAME_BODY_OFFSET_NED}
ABSOLUTE_FRAMES = {mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_FRAME_GLOBAL_INT}
RELATIVE_FRAMES = {mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                   mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}


def _vec(values: tuple[float, float, float]) -> tuple[float, float, float] | None:
    """A vector of finite floats, or None if any is not finite."""
    out = tuple(float(v) for v in values)
    return out if all(math.isfinite(v) for v in out) else None


def _rotate_yaw(v: tuple[float, float, float], yaw: float) -> tuple[float, float, float]:
    """Body (heading-frame) vector to NED."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


class VehicleProtocol:
    """MAVLink glue for one vehicle (see the module docstring)."""

    def __init__(self, vehicle: Vehicle, params: ParamServer,
                 missions: MissionServer | None = None, *, sysid: int = 1, compid: int = 1,
                 unix_start_s: float = 0.0,
                 stream_hz: Mapping[str, float] = DEFAULT_STREAM_HZ,
                 link_time_scale: float = 1.0) -> None:
        if not (math.isfinite(link_time_scale) and link_time_scale > 0):
            raise ValueError(f"link_time_scale must be > 0, got {link_time_scale}")
        self.vehicle = vehicle
        self.link_time_scale = float(link_time_scale)
        vehicle.link_time_scale = self.link_time_scale
        self.params = params
        self.missions = missions or MissionServer(sysid=sysid, compid=compid)
        self.missions.home = vehicle.home  # fence and rally items are decoded about it
        self.sysid, self.compid = sysid, compid
        self.streams = StreamScheduler(stream_hz)
        self.mission = MissionBridge(vehicle)
        self.telemetry = Telemetry(vehicle, vehicle.home, sysid, compid, unix_start_s,
                                   self.mission)
        self.commands = CommandHandler(vehicle, self.telemetry, self.streams, sysid, compid,
                                       link_time_scale=self.link_time_scale,
                                       set_param=self._set_param)
        self.mav = self.telemetry.mav
        self._mission_version = self.missions.version
        self._area_versions = (self.missions.versions[FENCE], self.missions.versions[RALLY])
        self._last_current: tuple[int, ...] | None = None
        self._chunk_id = 0
        self._warned_s: dict[str, float] = {}

    # -- input ----------------------------------------------------------------------

    def handle(self, msg: Message, now_s: float, peer: Hashable,
               trusted: bool = True) -> Outgoing:
        """Act on one decoded message from ``peer`` at simulated time ``now_s``."""
        kind = msg.get_type()
        if msg.get_srcSystem() == self.sysid and msg.get_srcComponent() == self.compid:
            return []  # our own echo
        out: Outgoing = []
        misc = handle_misc(msg, now_s, int(round(self.vehicle.t_s * 1e9)),
                           sysid=self.sysid, compid=self.compid)
        if misc is not None:
            out = [(peer, m) for m in misc]
        elif kind == "HEARTBEAT":
            if trusted and msg.type == mavlink2.MAV_TYPE_GCS:
                self.vehicle.gcs_heartbeat(now_s)
        elif kind in PARAM_TYPES:
            if kind == "PARAM_REQUEST_LIST" and self._for_us(msg):
                self.vehicle.announce_controller()  # ArduPilot sends its banner here too
            for m in self.params.handle(msg, self._link_s(now_s), trusted):
                out.append((BROADCAST if m.get_type() == "PARAM_VALUE" else peer, m))
        elif kind in MISSION_TYPES:
            out = self._mission(msg, now_s, peer, trusted)
        elif kind == "MISSION_SET_CURRENT":
            out = self._mission_set_current(msg, now_s, trusted)
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            out = [(peer, m) for m in self.commands.handle(msg, now_s, trusted)]
        elif kind == "SET_MODE":
            out = self._set_mode(msg, now_s, peer, trusted)
        elif kind in TARGET_TYPES:
            if trusted and self._for_us(msg):
                self._target(msg, now_s)
        return out + self._events()

    # -- output ---------------------------------------------------------------------

    def poll(self, now_s: float) -> Outgoing:
        """Everything due at ``now_s`` (the vehicle is expected to be stepped there)."""
        out = self._events()
        t = self.vehicle.t_s
        self.telemetry.battery.update(t, self.vehicle)
        for name in self.streams.due(t):
            msg = self.telemetry.build(name)
            if msg is not None:
                out.append((BROADCAST, msg))
        out += [(BROADCAST, m) for m in self.params.poll(self._link_s(now_s))]
        out += self.missions.poll(self._link_s(now_s))
        return out

    def _set_param(self, name: str, value: float, now_s: float) -> list[Message]:
        """A parameter a command sets (MAV_CMD_DO_FENCE_ENABLE): stored, carried into the
        vehicle and saved as a PARAM_SET's would be; its PARAM_VALUE."""
        return self.params.set_value(name, value, self._link_s(now_s), notify=True)

    def _link_s(self, now_s: float) -> float:
        """The link's clock: simulated time divided by ``link_time_scale``."""
        return now_s / self.link_time_scale

    def min_stream_interval_s(self) -> float:
        """Shortest interval (s) of any enabled stream (inf if none)."""
        return self.streams.min_interval_s()

    def _events(self) -> Outgoing:
        """The vehicle's events, then MISSION_CURRENT if it changed."""
        out = self._vehicle_events()
        key = self.telemetry.mission_current_fields()
        if key != self._last_current:
            self._last_current = key
            out.append((BROADCAST, self.mav.mission_current_encode(*key)))
        return out

    def _vehicle_events(self) -> Outgoing:
        """STATUSTEXTs and MISSION_ITEM_REACHEDs for the vehicle's events."""
        out: Outgoing = []
        for ev in self.vehicle.take_events():
            if ev.kind == "text":
                self._chunk_id = self._chunk_id % 65535 + 1
                out += [(BROADCAST, m) for m in
                        self.telemetry.statustext(ev.text, ev.severity, self._chunk_id)]
            elif ev.kind == "reached":
                out.append((BROADCAST, self.telemetry.mission_item_reached(ev.step)))
        return out

    # -- missions -------------------------------------------------------------------

    def _mission(self, msg: Message, now_s: float, peer: Hashable, trusted: bool) -> Outgoing:
        kind = msg.get_type()
        if (kind in ("MISSION_ITEM", "MISSION_ITEM_INT") and msg.current in (2, 3)
                and not self.missions.uploading):
            return self._guided_item(msg, now_s, peer, trusted)
        if not trusted:
            if kind in ("MISSION_COUNT", "MISSION_CLEAR_ALL") and self._for_us(msg):
                client = (msg.get_srcSystem(), msg.get_srcComponent())
                return [(peer, self.mav.mission_ack_encode(
                    *client, mavlink2.MAV_MISSION_DENIED, msg.mission_type))]
            if kind in ("MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_ACK"):
                return []
        out = list(self.missions.handle(msg, self._link_s(now_s), peer))
        if self.missions.version != self._mission_version:
            self._mission_version = self.missions.version
            self.vehicle.step(now_s)
            out += self._vehicle_events()  # numbered by the plan they happened in
            self.mission.load(self.missions.items, now_s)
        areas = (self.missions.versions[FENCE], self.missions.versions[RALLY])
        if areas != self._area_versions:
            self._area_versions = areas
            self.vehicle.set_fence(self.missions.fence, now_s)
            self.vehicle.set_rally(self.missions.rally, now_s)
        return out

    def _mission_set_current(self, msg: Message, now_s: float, trusted: bool) -> Outgoing:
        if not self._for_us(msg):
            return []
        if trusted:
            self.mission.set_current(int(msg.seq), now_s)
        self._last_current = None  # answer with MISSION_CURRENT whatever happened
        return []

    def _guided_item(self, msg: Message, now_s: float, peer: Hashable,
                     trusted: bool) -> Outgoing:
        if not self._for_us(msg):
            return []
        client = (msg.get_srcSystem(), msg.get_srcComponent())

        def ack(result: int) -> Outgoing:
            return [(peer, self.mav.mission_ack_encode(*client, result, 0))]

        if not trusted:
            return ack(mavlink2.MAV_MISSION_DENIED)
        item = decode_item(msg)
        if item.frame not in ABSOLUTE_FRAMES | RELATIVE_FRAMES:
            return ack(mavlink2.MAV_MISSION_UNSUPPORTED_FRAME)
        if not math.isfinite(item.z):
            return ack(mavlink2.MAV_MISSION_INVALID_PARAM7)
        alt = item.z - self.vehicle.home.alt_m if item.frame in ABSOLUTE_FRAMES else item.z
        pos = self.vehicle.flight.pos_ned
        north, east = float(pos[0]), float(pos[1])
        if msg.current == 2:
            lat, lon = item.x / 1e7, item.y / 1e7
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                return ack(mavlink2.MAV_MISSION_INVALID_PARAM5_X)
            north, east = global_to_local(lat, lon, self.vehicle.home)
        if self.vehicle.mode != Mode.GUIDED:
            self.vehicle.say("Guided point refused: not in GUIDED", SEVERITY_WARNING)
            return ack(mavlink2.MAV_MISSION_ERROR)
        outcome = self.vehicle.reposition(now_s, north, east, alt, change_mode=False)
        return ack(mavlink2.MAV_MISSION_ACCEPTED if outcome.ok else mavlink2.MAV_MISSION_ERROR)

    # -- modes and targets ----------------------------------------------------------

    def _set_mode(self, msg: Message, now_s: float, peer: Hashable, trusted: bool) -> Outgoing:
        if msg.target_system not in (0, self.sysid):
            return []
        client = (msg.get_srcSystem(), msg.get_srcComponent())
        result = mavlink2.MAV_RESULT_DENIED
        if trusted and msg.base_mode & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            if self.vehicle.set_mode(int(msg.custom_mode), now_s).ok:
                result = mavlink2.MAV_RESULT_ACCEPTED
        return [(peer, self.mav.command_ack_encode(mavlink2.MAVLINK_MSG_ID_SET_MODE, result,
                                                   0, 0, *client))]

    def _for_us(self, msg: Message) -> bool:
        return (msg.target_system in (0, self.sysid)
                and getattr(msg, "target_component", 0) in (0, self.compid))

    def _target(self, msg: Message, now_s: float) -> None:
        """SET_POSITION_TARGET_*: build the setpoint the type_mask asks for."""
        mask = int(msg.type_mask)
        frame = int(msg.coordinate_frame)
        v = self.vehicle
        yaw_now = v.flight.euler_rad[2]
        pos = vel = acc = None
        if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
            if frame not in LOCAL_FRAMES:
                return self._warn("frame", f"Target ignored: frame {frame} not supported")
            if not mask & POS_IGNORE:
                pos = _vec((msg.x, msg.y, msg.z))
                if pos is None:
                    return self._warn("nan", "Target ignored: non-finite position")
                if frame in OFFSET_FRAMES:
                    off = _rotate_yaw(pos, yaw_now) if frame in BODY_FRAMES else pos
                    here = v.flight.pos_ned
                    pos = (here[0] + off[0], here[1] + off[1], here[2] + off[2])
        else:
            if frame not in ABSOLUTE_FRAMES | RELATIVE_FRAMES:
                return self._warn("frame", f"Target ignored: frame {frame} not supported")
            if not mask & POS_IGNORE:
                lat, lon = msg.lat_int / 1e7, msg.lon_int / 1e7
                if not (math.isfinite(msg.alt) and -90 <= lat <= 90 and -180 <= lon <= 180):
                    return self._warn("nan", "Target ignored: bad latitude/longitude/alt")
                north, east = global_to_local(lat, lon, v.home)
                alt = msg.alt - v.home.alt_m if frame in ABSOLUTE_FRAMES else msg.alt
                pos = (north, east, -alt)
        if not mask & VEL_IGNORE:
            vel = _vec((msg.vx, msg.vy, msg.vz))
            if vel is None:
                return self._warn("nan", "Target ignored: non-finite velocity")
        if not mask & ACC_IGNORE:
            acc = _vec((msg.afx, msg.afy, msg.afz))
            if acc is None:
                return self._warn("nan", "Target ignored: non-finite acceleration")
        if frame in BODY_FRAMES:
            vel = None if vel is None else _rotate_yaw(vel, yaw_now)
            acc = None if acc is None else _rotate_yaw(acc, yaw_now)
        yaw = None if mask & YAW_IGNORE else float(msg.yaw)
        yaw_rate = None if mask & YAW_RATE_IGNORE else float(msg.yaw_rate)
        if (yaw is not None and not math.isfinite(yaw)) or (
                yaw_rate is not None and not math.isfinite(yaw_rate)):
            return self._warn("nan", "Target ignored: non-finite yaw")
        outcome = v.set_target(now_s, pos, vel, acc, yaw, yaw_rate)
        if not outcome.ok:
            self._warn(outcome.text, f"Target ignored: {outcome.text}")
        return None

    def _warn(self, key: str, text: str) -> None:
        """A STATUSTEXT warning, at most one per ``WARN_INTERVAL_S`` per kind."""
        t = self._link_s(self.vehicle.t_s)
        if t - self._warned_s.get(key, -np.inf) >= WARN_INTERVAL_S:
            self._warned_s[key] = t
            self.vehicle.say(text, SEVERITY_WARNING)
