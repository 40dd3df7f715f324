"""The scripted vehicle of the ground-station link tests (``FakeVehicle``), on the test's
fake time: a fake, for what the real vehicle cannot be made to do (refuse any command
with any MAV_RESULT and no reason, or never answer it; lose every Nth packet or one
PARAM_VALUE; fall silent; jump to a mission item). Its mission, fence and rally store
and its parameter server are the vehicle's own (``autopilot.mavlink``), its modes,
parameters, controller labels, identity and texts the autopilot's. Tests of what the
real vehicle does use it (``tests.support.gcs_real_vehicle``,
``tests.support.gcs_link_rig.VehicleRig``); the transports that carry a vehicle's
packets to a link are ``tests.support.gcs_fake_links``."""

from __future__ import annotations

from dataclasses import astuple, dataclass, field
from functools import cache

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.control import registry
from autopilot.control.gains import default_gains
from autopilot.flight.flight import Flight
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.param_spec import ParamSpec
from autopilot.mavlink.params_table import param_specs
from autopilot.mavlink.vehicle_identity import MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_TYPE_TRICOPTER
from autopilot.mission.model import Home
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle

R = mavlink2
FAKE_PARAMS = ("CTRL_TYPE", "PID_X_KP", "PID_X_KD", "WPNAV_SPEED")
"""The fake vehicle's parameters: the real table's entries of these names (WPNAV_SPEED in
cm/s), in this order."""
LABELS = {c.ctrl_type: c.label for c in registry.CONTROLLERS}
"""CTRL_TYPE -> the label the vehicle announces ('Controller: <LABEL>')."""
HOME = astuple(Home())
"""The vehicle's default home (lat deg, lon deg, alt m AMSL)."""


def real_specs(names: tuple[str, ...] = FAKE_PARAMS) -> list[ParamSpec]:
    """The vehicle's own ParamSpecs (defaults: shipped gains, first controller)."""
    table = {s.name: s for s in param_specs(
        {c: default_gains(c) for c in registry.names()}, registry.names()[0])}
    return [table[n] for n in names]


SPECS = real_specs()


@cache
def no_mission_refusal() -> str:
    """What the vehicle says to MISSION_START without a mission (asked of a real one)."""
    return Vehicle(Flight(), Home()).start_mission(0.0).text


@dataclass
class FakeVehicle:
    """A scripted ArduCopter-like vehicle (``sysid``, default 1; compid 1) on fake time.

    ``speedup`` maps GCS seconds to vehicle seconds. ``refuse`` maps a command id to the
    MAV_RESULT it answers, without a STATUSTEXT (the real vehicle refuses only with
    DENIED and says why; a scripted refusal has no reason to give); ``silent`` commands
    get no ACK. As the autopilot's vehicle: ``prearm`` (non-empty) refuses arming with
    DENIED and then the STATUSTEXT 'PreArm: <prearm>' (the reason trails the ACK, in the
    format of ``Vehicle.arm``), MISSION_START without a mission is DENIED with the real
    vehicle's text (``no_mission_refusal``), and armed in AUTO with a mission it flies:
    it climbs to ``climb_to_m``, MISSION_CURRENT says ACTIVE and EXTENDED_SYS_STATE
    IN_AIR (both sent when they change). With ``finish_after_s``, that many vehicle
    seconds into the mission it is at its last item, lands and disarms. Missions, fences
    and rally points go to the vehicle's MissionServer (fences decoded about ``home``);
    AUTOPILOT_VERSION is sent, with ``capabilities``, only if those are given.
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
    home: tuple[float, float, float] | None = HOME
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
        self.missions = MissionServer(sysid=self.sysid,
                                      home=Home(*(self.home or HOME)))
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
        for _peer, reply in self.missions.handle(msg, now, "gcs"):
            self.emit(reply)
        for reply in self.params.handle(msg, now):
            self.emit(reply)
        if kind == "COMMAND_LONG":
            self.commands.append(msg)
            self._command(msg, now)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self.targets.append(msg)
            if self.custom_mode == Mode.GUIDED:
                self.pos_ned = (msg.x, msg.y, msg.z)
        elif kind == "MISSION_SET_CURRENT":
            self.set_seq(msg.seq)

    @property
    def flying_mission(self) -> bool:
        """Armed in AUTO with a mission: flying it."""
        return self.armed and self.custom_mode == Mode.AUTO and bool(self.missions.items)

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
            return no_mission_refusal()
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
        if result == R.MAV_RESULT_ACCEPTED:  # (refused by script: nothing done or said)
            self._execute(msg)
        self.emit(self.mav.command_ack_encode(cmd, result, 0, 0, msg.get_srcSystem(),
                                              msg.get_srcComponent()))

    def _execute(self, msg: R.MAVLink_message) -> None:
        """What an accepted command does."""
        cmd = msg.command
        if cmd == R.MAV_CMD_COMPONENT_ARM_DISARM:
            self.armed = msg.param1 == 1.0
            self.in_air = self.in_air and self.armed
        elif cmd == R.MAV_CMD_DO_SET_MODE:
            self.custom_mode = int(msg.param2)
        elif cmd == R.MAV_CMD_MISSION_START:
            self.custom_mode = int(Mode.AUTO)
            self.set_seq(0)
        elif cmd == R.MAV_CMD_DO_SET_MISSION_CURRENT:
            self.set_seq(int(msg.param1))
        elif cmd == R.MAV_CMD_NAV_LAND:
            self.custom_mode = int(Mode.LAND)
        elif (cmd == R.MAV_CMD_REQUEST_MESSAGE and self.capabilities is not None
              and int(msg.param1) == R.MAVLINK_MSG_ID_AUTOPILOT_VERSION):
            self.emit(self.mav.autopilot_version_encode(
                self.capabilities, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0))
        elif cmd == R.MAV_CMD_GET_HOME_POSITION and self.home is not None:
            lat, lon, alt = self.home
            self.emit(self.mav.home_position_encode(
                int(lat * 1e7), int(lon * 1e7), int(alt * 1000), 0.0, 0.0, 0.0,
                [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0))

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
                MAV_TYPE_TRICOPTER, MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.custom_mode,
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
