"""COMMAND_LONG / COMMAND_INT handling for the vehicle (I/O-free).

``CommandHandler.handle(msg, now_s, trusted)`` returns the COMMAND_ACK (addressed to the
sender) followed by any message the command asks for.  Rules:

- Unknown commands: MAV_RESULT_UNSUPPORTED at once.
- Bad fields (non-finite where a number is needed, out of range, an unknown mode or
  message id): MAV_RESULT_DENIED, nothing changed.
- Commands that change state are refused (DENIED) from untrusted senders (signing on,
  unsigned message), and their retransmissions are idempotent: the same command with
  the same fields from the same sender, as that sender's last state-changing command
  within ``RETRY_WINDOW_S`` of link time (simulated time / ``link_time_scale``), or any
  re-send with a higher ``confirmation``, gets the first answer again without being
  executed twice.
- A refusal by the vehicle is DENIED; the vehicle also says why in a STATUSTEXT.

Frames for positions in COMMAND_INT: 0/5 global with AMSL altitude, 3/6 global with
altitude above home.  COMMAND_LONG positions are taken as MAV_FRAME_GLOBAL (AMSL), as
ArduPilot converts them, except NAV_TAKEOFF whose param7 is above home (ArduCopter).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.streams import StreamScheduler, message_name
from autopilot.mavlink.telemetry import Telemetry
from autopilot.mission.geo import global_to_local
from autopilot.vehicle.events import SEVERITY_WARNING, Outcome
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle

Message = mavlink2.MAVLink_message
Client = tuple[int, int]

ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED
DENIED = mavlink2.MAV_RESULT_DENIED
UNSUPPORTED = mavlink2.MAV_RESULT_UNSUPPORTED
RETRY_WINDOW_S = 3.0
INT32_MAX = 2**31 - 1
FORCE_MAGIC = 21196
"""COMPONENT_ARM_DISARM param2 that forces arming/disarming (MAVLink's magic number)."""
ABSOLUTE_FRAMES = frozenset({0, 5})
RELATIVE_FRAMES = frozenset({3, 6})

CMD = mavlink2
STATE_COMMANDS = frozenset({
    CMD.MAV_CMD_COMPONENT_ARM_DISARM, CMD.MAV_CMD_NAV_TAKEOFF, CMD.MAV_CMD_NAV_LAND,
    CMD.MAV_CMD_NAV_RETURN_TO_LAUNCH, CMD.MAV_CMD_MISSION_START, CMD.MAV_CMD_DO_SET_MODE,
    CMD.MAV_CMD_DO_REPOSITION, CMD.MAV_CMD_SET_MESSAGE_INTERVAL,
    CMD.MAV_CMD_DO_SET_MISSION_CURRENT, CMD.MAV_CMD_DO_SET_SERVO, CMD.MAV_CMD_DO_FENCE_ENABLE,
    CMD.MAV_CMD_DO_LAND_START,
})
SetParam = Callable[[str, float, float], list[Message]]
"""(name, value, now_s) -> the PARAM_VALUE messages of a parameter a command sets."""


@dataclass(frozen=True)
class Command:
    """A command's fields whichever message carried it.

    ``p`` holds param1..param7 as floats; for COMMAND_INT, param5/6 are x/y as sent
    (integers, degE7 in global frames) and ``frame`` is set; COMMAND_LONG has frame None.
    """

    command: int
    p: tuple[float, float, float, float, float, float, float]
    frame: int | None
    confirmation: int
    client: Client

    @classmethod
    def from_message(cls, msg: Message) -> Command:
        client = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_type() == "COMMAND_INT":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y),
                 msg.z)
            return cls(msg.command, p, msg.frame, 0, client)
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
             msg.param7)
        return cls(msg.command, p, None, msg.confirmation, client)

    @property
    def key(self) -> bytes:
        """Identity for retransmission checks (NaN-safe: the bytes as sent)."""
        frame = -1 if self.frame is None else self.frame
        return struct.pack("<Hi7d", self.command, frame, *self.p)


@dataclass
class _Last:
    key: bytes
    t_s: float
    confirmation: int
    result: int


class CommandError(ValueError):
    """A field that makes the command invalid (answered DENIED)."""


def _finite(value: float, name: str) -> float:
    if not math.isfinite(value):
        raise CommandError(f"{name} must be a finite number, got {value}")
    return float(value)


def _whole(value: float, name: str, lo: int, hi: int) -> int:
    v = _finite(value, name)
    if v != int(v) or not lo <= v <= hi:
        raise CommandError(f"{name} must be a whole number in [{lo}, {hi}], got {value:g}")
    return int(v)


class CommandHandler:
    """Executes commands on a vehicle (see the module docstring)."""

    def __init__(self, vehicle: Vehicle, telemetry: Telemetry, streams: StreamScheduler,
                 sysid: int = 1, compid: int = 1, link_time_scale: float = 1.0,
                 set_param: SetParam | None = None) -> None:
        self.vehicle = vehicle
        self.set_param = set_param
        self.link_time_scale = link_time_scale
        self.telemetry = telemetry
        self.mission = telemetry.mission
        self.streams = streams
        self.sysid, self.compid = sysid, compid
        self.mav = telemetry.mav
        self._last: dict[Client, _Last] = {}
        self._handlers: dict[int, Callable[[Command, float], tuple[int, list[Message]]]] = {
            CMD.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            CMD.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            CMD.MAV_CMD_NAV_LAND: self._land,
            CMD.MAV_CMD_NAV_RETURN_TO_LAUNCH: self._rtl,
            CMD.MAV_CMD_MISSION_START: self._mission_start,
            CMD.MAV_CMD_DO_SET_MODE: self._set_mode,
            CMD.MAV_CMD_DO_REPOSITION: self._reposition,
            CMD.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_interval,
            CMD.MAV_CMD_GET_MESSAGE_INTERVAL: self._get_interval,
            CMD.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            CMD.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._capabilities,
            CMD.MAV_CMD_REQUEST_PROTOCOL_VERSION: self._protocol_version,
            CMD.MAV_CMD_GET_HOME_POSITION: self._home,
            CMD.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_current,
            CMD.MAV_CMD_DO_SEND_BANNER: self._banner,
            CMD.MAV_CMD_DO_SET_SERVO: self._set_servo,
            CMD.MAV_CMD_DO_FENCE_ENABLE: self._fence_enable,
            CMD.MAV_CMD_DO_LAND_START: self._land_start,
        }

    @property
    def supported(self) -> frozenset[int]:
        """Command ids this vehicle executes."""
        return frozenset(self._handlers)

    def for_us(self, msg: Message) -> bool:
        """True if the command is addressed to this component (or broadcast)."""
        return (msg.target_system in (0, self.sysid)
                and msg.target_component in (0, self.compid))

    def handle(self, msg: Message, now_s: float, trusted: bool = True) -> list[Message]:
        """COMMAND_ACK (and requested messages) for a COMMAND_LONG or COMMAND_INT."""
        if not self.for_us(msg):
            return []
        cmd = Command.from_message(msg)
        handler = self._handlers.get(cmd.command)
        if handler is None:
            return [self._ack(cmd, UNSUPPORTED)]
        changes_state = cmd.command in STATE_COMMANDS
        if changes_state and not trusted:
            return [self._ack(cmd, DENIED)]
        if changes_state:
            last = self._last.get(cmd.client)
            if last is not None and last.key == cmd.key and (
                    (now_s - last.t_s) / self.link_time_scale <= RETRY_WINDOW_S
                    or cmd.confirmation > last.confirmation):
                last.confirmation = cmd.confirmation
                return [self._ack(cmd, last.result)]
        try:
            result, extra = handler(cmd, now_s)
        except CommandError as exc:
            self.vehicle.say(f"{_name(cmd.command)}: {exc}", SEVERITY_WARNING)
            result, extra = DENIED, []
        if changes_state:
            self._last[cmd.client] = _Last(cmd.key, now_s, cmd.confirmation, result)
        return [self._ack(cmd, result)] + extra

    def _ack(self, cmd: Command, result: int) -> Message:
        return self.mav.command_ack_encode(cmd.command, result, 0, 0, *cmd.client)

    # -- handlers: (command, now) -> (MAV_RESULT, extra messages) ---------------------

    @staticmethod
    def _result(outcome: Outcome) -> tuple[int, list[Message]]:
        return (ACCEPTED if outcome.ok else DENIED), []

    def _arm_disarm(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        arm = _whole(cmd.p[0], "param1 (1 arm, 0 disarm)", 0, 1)
        force = cmd.p[1] == FORCE_MAGIC
        if arm:
            return self._result(self.vehicle.arm(now_s, force))
        return self._result(self.vehicle.disarm(now_s, force))

    def _takeoff(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        z = _finite(cmd.p[6], "altitude")
        alt = z - self.vehicle.home.alt_m if cmd.frame in ABSOLUTE_FRAMES else z
        return self._result(self.vehicle.takeoff(alt, now_s))

    def _land(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        return self._result(self.vehicle.set_mode(Mode.LAND, now_s))

    def _rtl(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        return self._result(self.vehicle.set_mode(Mode.RTL, now_s))

    def _mission_start(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        first = cmd.p[0]
        seq = None
        if math.isfinite(first) and first > 0:
            seq = _whole(first, "param1 (first item)", 0, 65535)
        return self._result(self.mission.start(now_s, seq))

    def _set_servo(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        """MAV_CMD_DO_SET_SERVO: param1 output (1..16), param2 PWM (us)."""
        channel = _whole(cmd.p[0], "param1 (servo output)", 1, 16)
        pwm = _whole(cmd.p[1], "param2 (PWM)", 0, 65535)
        return self._result(self.vehicle.set_servo(channel, pwm, now_s))

    def _fence_enable(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        """MAV_CMD_DO_FENCE_ENABLE, as ArduCopter: param1 0 disables and 1 enables the
        fence by setting FENCE_ENABLE (its PARAM_VALUE follows the ACK), 2 disables the
        floor only (this vehicle has no floor fence: nothing changes)."""
        what = _whole(cmd.p[0], "param1 (0 disable, 1 enable, 2 disable floor)", 0, 2)
        if what == 2:
            return ACCEPTED, []
        if self.set_param is None:
            raise CommandError("no parameter table to set FENCE_ENABLE in")
        return ACCEPTED, self.set_param("FENCE_ENABLE", float(what), now_s)

    def _land_start(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        """MAV_CMD_DO_LAND_START, as ArduCopter: fly the plan's landing sequence (AUTO_RTL);
        refused without one or on the ground (the vehicle says why)."""
        del cmd  # ArduCopter picks the sequence; this vehicle flies its plan's first
        return self._result(self.vehicle.set_mode(Mode.AUTO_RTL, now_s))

    def _set_mode(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        base = _whole(cmd.p[0], "param1 (base mode)", 0, 255)
        if not base & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            raise CommandError("only custom modes are supported (set MAV_MODE_FLAG_"
                               "CUSTOM_MODE_ENABLED and an ArduCopter mode number)")
        mode = _whole(cmd.p[1], "param2 (custom mode)", 0, 2**24)
        return self._result(self.vehicle.set_mode(mode, now_s))

    def _position(self, cmd: Command) -> tuple[float | None, float | None, float | None]:
        """(north, east, alt above home) of a command's x/y/z; None where unset."""
        home = self.vehicle.home
        x, y, z = cmd.p[4], cmd.p[5], cmd.p[6]
        if cmd.frame is None:
            lat, lon = x, y
            unset = not (math.isfinite(lat) and math.isfinite(lon)) or (lat == 0 and lon == 0)
            absolute = True
        else:
            if cmd.frame not in ABSOLUTE_FRAMES | RELATIVE_FRAMES:
                raise CommandError(f"frame {cmd.frame} not supported (0/5 global AMSL, "
                                   "3/6 global relative)")
            unset = INT32_MAX in (x, y) or (x == 0 and y == 0)
            lat, lon = x / 1e7, y / 1e7
            absolute = cmd.frame in ABSOLUTE_FRAMES
        north = east = None
        if not unset:
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                raise CommandError(f"latitude/longitude out of range: {lat}, {lon}")
            north, east = global_to_local(lat, lon, home)
        alt = None
        if math.isfinite(z):
            alt = z - home.alt_m if absolute else z
        elif not math.isnan(z):
            raise CommandError(f"altitude must be finite, got {z}")
        return north, east, alt

    def _reposition(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        speed, flags, _radius, yaw = cmd.p[0:4]
        for value, name in ((speed, "param1 (speed)"), (yaw, "param4 (yaw)")):
            if math.isinf(value):
                raise CommandError(f"{name} must be finite or NaN")
        flag_bits = _whole(flags, "param2 (flags)", 0, 255) if math.isfinite(flags) else 0
        north, east, alt = self._position(cmd)
        if north is None or east is None:
            pos = self.vehicle.flight.pos_ned
            north, east = float(pos[0]), float(pos[1])
        outcome = self.vehicle.reposition(
            now_s, north, east, alt,
            speed_m_s=speed if math.isfinite(speed) and speed > 0 else None,
            yaw_deg=yaw if math.isfinite(yaw) else None,
            change_mode=bool(flag_bits & mavlink2.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE))
        return self._result(outcome)

    def _set_interval(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        msg_id = _whole(cmd.p[0], "param1 (message id)", 0, 2**24)
        interval = _finite(cmd.p[1], "param2 (interval us)")
        name = message_name(msg_id)
        if name is None or not self.streams.supports(name):
            return DENIED, []  # silently: clients probe for messages at connect time
        if not self.streams.set_interval(name, interval):
            raise CommandError(f"interval {interval:g} us is not -1, 0 or > 0")
        return ACCEPTED, []

    def _get_interval(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        # MESSAGE_INTERVAL carries the id in a uint16: larger ids cannot be answered.
        msg_id = _whole(cmd.p[0], "param1 (message id)", 0, 2**16 - 1)
        interval = self.streams.interval_us_by_id(msg_id)
        return ACCEPTED, [self.mav.message_interval_encode(msg_id, interval)]

    def _request_message(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        msg_id = _whole(cmd.p[0], "param1 (message id)", 0, 2**24)
        if msg_id == mavlink2.MAVLINK_MSG_ID_MESSAGE_INTERVAL:
            return self._get_interval(replace_p0(cmd, cmd.p[1]), now_s)
        name = message_name(msg_id)
        msg = None if name is None else self.telemetry.build(name)
        if msg is None:
            return DENIED, []
        return ACCEPTED, [msg]

    def _capabilities(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        return ACCEPTED, [self.telemetry.autopilot_version()]

    def _protocol_version(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        """MAV_CMD_REQUEST_PROTOCOL_VERSION: ACCEPTED, then PROTOCOL_VERSION (param1 unused)."""
        return ACCEPTED, [self.telemetry.protocol_version()]

    def _home(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        return ACCEPTED, [self.telemetry.home_position()]

    def _banner(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        """MAV_CMD_DO_SEND_BANNER (ArduPilot): the identity texts again, here the controller."""
        self.vehicle.announce_controller()
        return ACCEPTED, []

    def _set_current(self, cmd: Command, now_s: float) -> tuple[int, list[Message]]:
        seq = _whole(cmd.p[0], "param1 (item)", -1, 65535)
        reset = math.isfinite(cmd.p[1]) and cmd.p[1] == 1
        if seq < 0:  # -1: keep the current item (only reset, if asked)
            if not reset:
                return ACCEPTED, []
            seq = self.mission.current_seq
        outcome = self.mission.set_current(seq, now_s, reset=reset)
        return self._result(outcome)


def replace_p0(cmd: Command, p0: float) -> Command:
    """The same command with param1 replaced."""
    return Command(cmd.command, (p0,) + cmd.p[1:], cmd.frame, cmd.confirmation, cmd.client)


def _name(command: int) -> str:
    entry = mavlink2.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"command {command}"
