"""Fakes for the ground-station tests: the scripted vehicle (heartbeat, telemetry, commands,
mission and parameter servers from ``autopilot.mavlink``), on the test's fake time. The
transports that carry its packets to a link, and a fake link for the app, are
``tests.support.gcs_fake_links``."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.control import registry
from autopilot.control.gains import default_gains
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.param_spec import ParamSpec
from autopilot.mavlink.params_table import param_specs
from autopilot.mission.areas import FenceError
from autopilot.mission.fence import fence_from_mav_items, rally_from_mav_items
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home
from autopilot.mission.wire import decode_item, item_to_message

R = mavlink2
FAKE_PARAMS = ("CTRL_TYPE", "PID_X_KP", "PID_X_KD", "WPNAV_SPEED")
"""The fake vehicle's parameters: the real table's entries of these names (WPNAV_SPEED in
cm/s), in this order."""
LABELS = {c.ctrl_type: c.label for c in registry.CONTROLLERS}
"""CTRL_TYPE -> the label the vehicle announces ('Controller: <LABEL>')."""


def real_specs(names: tuple[str, ...] = FAKE_PARAMS) -> list[ParamSpec]:
    """The vehicle's own ParamSpecs (defaults: shipped gains, first controller)."""
    table = {s.name: s for s in param_specs(
        {c: default_gains(c) for c in registry.names()}, registry.names()[0])}
    return [table[n] for n in names]


SPECS = real_specs()
FENCE_AND_RALLY = (R.MAV_PROTOCOL_CAPABILITY_MISSION_INT | R.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                   | R.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                   | R.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
"""AUTOPILOT_VERSION.capabilities of an ArduCopter that stores fences and rally points."""


@dataclass
class TypedStore:
    """One mission_type's store (fence 1 or rally 2) as ArduCopter keeps it: COUNT,
    REQUEST_INT/ITEM_INT, ACK upload (validated whole: a bad fence is refused with
    MAV_MISSION_INVALID and the stored one kept), REQUEST_LIST/REQUEST_INT download,
    CLEAR_ALL. No retries: the fake link loses nothing."""

    mission_type: int
    items: tuple[MavItem, ...] = ()
    uploads: int = 0
    refuse: int | None = None  # a MAV_MISSION_RESULT to answer every upload with
    _incoming: list[MavItem] | None = None
    _count: int = 0
    _client: tuple[int, int] = (0, 0)

    def handle(self, mav: R.MAVLink, msg: R.MAVLink_message, home: Home
               ) -> list[R.MAVLink_message]:
        kind, client = msg.get_type(), (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "MISSION_COUNT":
            self._client, self._count, self._incoming = client, msg.count, []
            if msg.count == 0:
                return [self._commit(mav, home)]
            return [mav.mission_request_int_encode(*client, 0, self.mission_type)]
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self._incoming is not None:
            if msg.seq != len(self._incoming) or client != self._client:
                return []
            self._incoming.append(decode_item(msg))
            if len(self._incoming) < self._count:
                return [mav.mission_request_int_encode(*client, len(self._incoming),
                                                       self.mission_type)]
            return [self._commit(mav, home)]
        if kind == "MISSION_REQUEST_LIST":
            return [mav.mission_count_encode(*client, len(self.items), self.mission_type)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and msg.seq < len(self.items):
            out = item_to_message(mav, self.items[msg.seq], client)
            out.mission_type = self.mission_type
            return [out]
        if kind == "MISSION_CLEAR_ALL":
            self.items = ()
            return [mav.mission_ack_encode(*client, R.MAV_MISSION_ACCEPTED, self.mission_type)]
        return []

    def _commit(self, mav: R.MAVLink, home: Home) -> R.MAVLink_message:
        items = [replace(it, seq=i, mission_type=self.mission_type)
                 for i, it in enumerate(self._incoming or [])]
        self._incoming = None
        if self.refuse is not None:
            return mav.mission_ack_encode(*self._client, self.refuse, self.mission_type)
        try:
            (fence_from_mav_items if self.mission_type == 1 else rally_from_mav_items)(
                items, home)
        except FenceError:
            return mav.mission_ack_encode(*self._client, R.MAV_MISSION_INVALID,
                                          self.mission_type)
        self.items, self.uploads = tuple(items), self.uploads + 1
        return mav.mission_ack_encode(*self._client, R.MAV_MISSION_ACCEPTED, self.mission_type)

MODES = {"STABILIZE": 0, "AUTO": 3, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9}


@dataclass
class FakeVehicle:
    """A scripted ArduCopter-like vehicle (``sysid``, default 1; compid 1) on fake time.

    ``speedup`` maps GCS seconds to vehicle seconds. ``refuse`` maps a command id to the
    MAV_RESULT it answers (with a STATUSTEXT saying why); ``silent`` commands get no ACK.
    As the autopilot's vehicle: ``prearm`` (non-empty) refuses arming with DENIED and then
    the STATUSTEXT 'PreArm: <prearm>' (the reason trails the ACK), MISSION_START without
    a mission is DENIED ('Mission start refused: no mission'), and armed in AUTO with a
    mission it flies: it climbs to ``climb_to_m``, MISSION_CURRENT says ACTIVE and
    EXTENDED_SYS_STATE IN_AIR (both sent when they change). With ``finish_after_s``,
    that many vehicle seconds into the mission it is at its last item, lands and disarms.
    """

    speedup: float = 1.0
    custom_mode: int = 0
    armed: bool = False
    pos_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mission_seq: int = 0
    refuse: dict[int, int] = field(default_factory=dict)
    silent: set[int] = field(default_factory=set)
    drop_every: int = 0
    drop_param_index: int | None = None
    alive: bool = True
    announce: bool = True
    home: tuple[float, float, float] | None = (47.397742, 8.545594, 488.0)
    prearm: str = ""
    climb_to_m: float = 3.0
    in_air: bool = False
    capabilities: int | None = None
    sysid: int = 1
    finish_after_s: float | None = None
    mission_starts: list[float] = field(default_factory=list)  # vehicle times (s)

    def __post_init__(self) -> None:
        self.mav = R.MAVLink(None, srcSystem=self.sysid, srcComponent=1)
        self.parser = R.MAVLink(None)
        self.missions = MissionServer(sysid=self.sysid)
        self.fence = TypedStore(1)
        self.rally = TypedStore(2)
        self.params = ParamServer(SPECS, sysid=self.sysid, on_change=self._param_changed)
        self.outbox: list[R.MAVLink_message] = []
        self.received: list[R.MAVLink_message] = []
        self.commands: list[R.MAVLink_message] = []
        self.targets: list[R.MAVLink_message] = []
        self.t0: float | None = None
        self._next_hb = 0.0
        self._next_pos = 0.0
        self._sent = 0
        self._status: tuple[int, ...] | None = None  # last MISSION_CURRENT/landed state sent
        self._was_flying = False

    # ---- wire ------------------------------------------------------------------------

    def time_boot_ms(self, now: float) -> int:
        return int((now - (self.t0 or 0.0)) * self.speedup * 1000)

    def emit(self, msg: R.MAVLink_message) -> None:
        """Queue ``msg`` for the GCS, packed and decoded as the wire would."""
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self._sent += 1
        if self.drop_every and self._sent % self.drop_every == 0:
            return
        if (self.drop_param_index is not None and msg.get_type() == "PARAM_VALUE"
                and msg.param_index == self.drop_param_index):
            self.drop_param_index = None
            return
        (decoded,) = self.parser.parse_buffer(buf)
        self.outbox.append(decoded)

    def deliver(self, buf: bytes, now: float) -> None:
        """A packet from the GCS."""
        if not self.alive:
            return
        for msg in self.parser.parse_buffer(buf) or []:
            self.received.append(msg)
            self.handle(msg, now)

    # ---- behaviour -------------------------------------------------------------------

    def handle(self, msg: R.MAVLink_message, now: float) -> None:
        kind = msg.get_type()
        store = self._typed_store(msg)
        if store is not None:
            lat, lon, alt = self.home or (47.397742, 8.545594, 488.0)
            for reply in store.handle(self.mav, msg, Home(lat, lon, alt)):
                self.emit(reply)
        else:
            for _peer, reply in self.missions.handle(msg, now, "gcs"):
                self.emit(reply)
        for reply in self.params.handle(msg, now):
            self.emit(reply)
        if kind == "COMMAND_LONG":
            self.commands.append(msg)
            self._command(msg, now)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self.targets.append(msg)
            if self.custom_mode == MODES["GUIDED"]:
                self.pos_ned = (msg.x, msg.y, msg.z)
        elif kind == "MISSION_SET_CURRENT":
            self.set_seq(msg.seq)

    def _typed_store(self, msg: R.MAVLink_message) -> TypedStore | None:
        """The fence or rally store a mission message is for (None: the mission server)."""
        if not msg.get_type().startswith("MISSION_") or self.capabilities is None:
            return None
        mtype = getattr(msg, "mission_type", 0)
        bits = {1: R.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
                2: R.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY}
        if mtype not in bits or not self.capabilities & bits[mtype]:
            return None
        return self.fence if mtype == 1 else self.rally

    @property
    def flying_mission(self) -> bool:
        """Armed in AUTO with a mission: flying it."""
        return self.armed and self.custom_mode == MODES["AUTO"] and bool(self.missions.items)

    def mission_state(self) -> int:
        """MISSION_CURRENT.mission_state."""
        if not self.missions.items:
            return R.MISSION_STATE_NO_MISSION
        return R.MISSION_STATE_ACTIVE if self.flying_mission else R.MISSION_STATE_NOT_STARTED

    def _refusal(self, msg: R.MAVLink_message) -> str:
        """Why the vehicle refuses a command ('' if it does not), as the real one says."""
        cmd = msg.command
        if cmd == R.MAV_CMD_COMPONENT_ARM_DISARM and msg.param1 == 1.0 and self.prearm:
            return f"PreArm: {self.prearm}"
        if cmd == R.MAV_CMD_MISSION_START and not self.missions.items:
            return "Mission start refused: no mission"
        return ""

    def _command(self, msg: R.MAVLink_message, now: float) -> None:
        cmd = msg.command
        if cmd in self.silent or msg.target_system not in (0, self.sysid):
            return
        result = self.refuse.get(cmd, R.MAV_RESULT_ACCEPTED)
        why = self._refusal(msg) if result == R.MAV_RESULT_ACCEPTED else ""
        if why:
            self.emit(self.mav.command_ack_encode(cmd, R.MAV_RESULT_DENIED, 0, 0,
                                                  msg.get_srcSystem(), msg.get_srcComponent()))
            self.emit(self.mav.statustext_encode(R.MAV_SEVERITY_WARNING, why.encode()))
            return
        if result != R.MAV_RESULT_ACCEPTED:
            self.emit(self.mav.statustext_encode(R.MAV_SEVERITY_CRITICAL, b"PreArm: test refusal"))
        elif cmd == R.MAV_CMD_COMPONENT_ARM_DISARM:
            self.armed = msg.param1 == 1.0
            self.in_air = self.in_air and self.armed
        elif cmd == R.MAV_CMD_DO_SET_MODE:
            self.custom_mode = int(msg.param2)
        elif cmd == R.MAV_CMD_MISSION_START:
            self.custom_mode = MODES["AUTO"]
            self.set_seq(0)
        elif cmd == 224:  # DO_SET_MISSION_CURRENT
            self.set_seq(int(msg.param1))
        elif cmd == R.MAV_CMD_NAV_LAND:
            self.custom_mode = MODES["LAND"]
        elif (cmd == R.MAV_CMD_REQUEST_MESSAGE and self.capabilities is not None
              and int(msg.param1) == R.MAVLINK_MSG_ID_AUTOPILOT_VERSION):
            self.emit(self.mav.autopilot_version_encode(
                self.capabilities, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0))
        elif cmd == R.MAV_CMD_GET_HOME_POSITION and self.home is not None:
            lat, lon, alt = self.home
            self.emit(self.mav.home_position_encode(
                int(lat * 1e7), int(lon * 1e7), int(alt * 1000), 0.0, 0.0, 0.0,
                [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0))
        self.emit(self.mav.command_ack_encode(cmd, result, 0, 0, msg.get_srcSystem(),
                                              msg.get_srcComponent()))

    def _param_changed(self, name: str, value: float) -> None:
        """Announce a new controller as the vehicle does: 'Controller: <LABEL>'."""
        if name == "CTRL_TYPE" and self.announce:
            label = LABELS[int(value)]
            self.emit(self.mav.statustext_encode(R.MAV_SEVERITY_INFO,
                                                 f"Controller: {label}".encode()))

    def set_seq(self, seq: int) -> None:
        self.mission_seq = seq
        self._send_status(force=True)

    def _send_status(self, force: bool = False) -> None:
        """MISSION_CURRENT and EXTENDED_SYS_STATE, when they changed (or ``force``)."""
        self.in_air = self.in_air or self.flying_mission
        status = (self.mission_seq, len(self.missions.items), self.mission_state(),
                  int(self.in_air))
        if status == self._status and not force:
            return
        self._status = status
        seq, total, state, _ = status
        self.emit(self.mav.mission_current_encode(seq, total, state, 0))
        self.emit(self.mav.extended_sys_state_encode(
            R.MAV_VTOL_STATE_UNDEFINED,
            R.MAV_LANDED_STATE_IN_AIR if self.in_air else R.MAV_LANDED_STATE_ON_GROUND))

    def step(self, now: float) -> None:
        """Heartbeat at 1 Hz and position at 20 Hz (vehicle time), params as due."""
        if not self.alive:
            return
        if self.t0 is None:
            self.t0 = now
        for reply in self.params.poll(now):
            self.emit(reply)
        for _peer, reply in self.missions.poll(now):
            self.emit(reply)
        vt = (now - self.t0) * self.speedup
        self._finish(vt)
        if vt >= self._next_hb:
            self._next_hb = vt + 1.0
            base = R.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                R.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            self.emit(self.mav.heartbeat_encode(
                R.MAV_TYPE_TRICOPTER, R.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.custom_mode,
                R.MAV_STATE_ACTIVE if self.armed else R.MAV_STATE_STANDBY))
        self._send_status()
        if vt >= self._next_pos:
            self._next_pos = vt + 0.05
            n, e, d = self.pos_ned
            if self.flying_mission and d > -self.climb_to_m:  # climbs at 1 m/s
                self.pos_ned = (n, e, max(d - 0.05, -self.climb_to_m))
            self.emit(self.mav.local_position_ned_encode(
                self.time_boot_ms(now), *self.pos_ned, 0.0, 0.0, 0.0))


    def _finish(self, vt: float) -> None:
        """Note when the mission began; end it ``finish_after_s`` later (landed)."""
        flying = self.flying_mission
        if flying and not self._was_flying:
            self.mission_starts.append(vt)
        self._was_flying = flying
        if not flying or self.finish_after_s is None:
            return
        if vt - self.mission_starts[-1] >= self.finish_after_s:
            self.armed = self.in_air = self._was_flying = False
            self.pos_ned = (self.pos_ned[0], self.pos_ned[1], 0.0)
            self.set_seq(len(self.missions.items) - 1)
