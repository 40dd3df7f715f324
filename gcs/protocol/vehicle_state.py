"""What the ground station knows about the vehicle, built from decoded MAVLink messages.

``VehicleState.handle(msg, now_s)`` folds one message from the vehicle into the state;
``snapshot(now_s)`` returns an immutable ``Snapshot`` for the UI and the headless
commands. ``now_s`` is the GCS's monotonic clock (s); vehicle times (``time_boot_ms``)
are kept separately as ``vehicle_time_s``. No I/O.

Link quality: message rate and packet loss (from gaps in the MAVLink sequence numbers
of each (sysid, compid) source) over a sliding window of ``window_s`` seconds.

GPS fix and EKF health (``gcs.protocol.nav_health``): the latest GPS_RAW_INT and
EKF_STATUS_REPORT, marked stale when none came for ``nav_health.STALE_S`` of vehicle time
(or the heartbeat is lost).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.protocol.nav_health import (
    STALE_S,
    EkfStatus,
    GpsStatus,
    decode_ekf_status_report,
    decode_gps_raw_int,
)

Message = mavlink2.MAVLink_message

ARDUCOPTER_MODES: dict[int, str] = {
    0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
    7: "CIRCLE", 9: "LAND", 16: "POSHOLD", 17: "BRAKE", 21: "SMART_RTL",
}
"""ArduCopter custom_mode numbers (the vehicle's identity, docs/design.md §7)."""
MODE_NUMBERS: dict[str, int] = {name: num for num, name in ARDUCOPTER_MODES.items()}

LANDED_STATES = {0: "UNDEFINED", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKEOFF", 4: "LANDING"}
MAV_TYPE_GCS = mavlink2.MAV_TYPE_GCS
SERVO_CHANNELS = (1, 2, 4, 7)
"""SERVO_OUTPUT_RAW channels of motors 1-3 and the tail servo (ArduPilot's tri frame)."""


def mode_name(custom_mode: int) -> str:
    """ArduCopter mode name, or ``MODE <n>`` for numbers it does not name."""
    return ARDUCOPTER_MODES.get(custom_mode, f"MODE {custom_mode}")


def mode_number(name: str) -> int:
    """custom_mode for an ArduCopter mode name (case-insensitive); ValueError if unknown."""
    try:
        return MODE_NUMBERS[name.strip().upper()]
    except KeyError:
        known = ", ".join(MODE_NUMBERS)
        raise ValueError(f"unknown mode {name!r} (known: {known})") from None


@dataclass(frozen=True)
class Snapshot:
    """Immutable view of link and vehicle at one instant (SI units, NED, degrees for
    attitude). ``None`` where nothing has been received yet."""

    now_s: float = 0.0
    connected: bool = False
    ever_connected: bool = False
    heartbeat_age_s: float | None = None
    sysid: int | None = None
    compid: int | None = None
    msg_rate_hz: float = 0.0
    loss_pct: float = 0.0
    mode: str = "-"
    custom_mode: int | None = None
    armed: bool = False
    system_status: str = "-"
    landed_state: str = "UNDEFINED"
    battery_v: float | None = None
    battery_pct: int | None = None
    ctrl_type: int | None = None
    controller_label: str | None = None
    vehicle_time_s: float | None = None
    pos_ned: tuple[float, float, float] | None = None
    vel_ned: tuple[float, float, float] | None = None
    attitude_deg: tuple[float, float, float] | None = None
    target_ned: tuple[float, float, float] | None = None
    tracking_error_m: float | None = None
    servo_us: tuple[int, int, int, int] | None = None
    mission_seq: int | None = None
    mission_total: int | None = None
    mission_state: int | None = None
    reached: frozenset[int] = frozenset()
    home: tuple[float, float, float] | None = None
    gps: GpsStatus | None = None
    ekf: EkfStatus | None = None
    streaming: bool = False
    tlog_path: str | None = None

    @property
    def initialising(self) -> bool:
        """True while the vehicle heartbeats MAV_STATE_BOOT (it is starting: ArduPilot
        initialising, this project's vehicle loading its flight kernels; it refuses to
        arm until its heartbeat says STANDBY)."""
        return self.system_status == "BOOT"

    @property
    def altitude_m(self) -> float | None:
        """Altitude above home (m, up)."""
        return None if self.pos_ned is None else -self.pos_ned[2]

    @property
    def controller(self) -> str:
        """The controller label the vehicle last announced, else ``CTRL_TYPE n`` from the
        parameter, else '-'."""
        if self.controller_label is not None:
            return self.controller_label
        return f"CTRL_TYPE {self.ctrl_type}" if self.ctrl_type is not None else "-"


@dataclass
class _Quality:
    """Per-source sequence tracking and windowed counters."""

    last_seq: dict[tuple[int, int], int] = field(default_factory=dict)
    received: int = 0
    lost: int = 0
    samples: deque = field(default_factory=lambda: deque(maxlen=64))  # (t, received, lost)

    def count(self, msg: Message) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        seq = msg.get_seq()
        last = self.last_seq.get(src)
        if last is not None:
            gap = (seq - last - 1) % 256
            if gap < 128:  # a big jump backwards is a reboot or a duplicate, not loss
                self.lost += gap
        self.last_seq[src] = seq
        self.received += 1


class VehicleState:
    """Folds vehicle messages into the picture the GCS shows (see module doc)."""

    def __init__(self, heartbeat_timeout_s: float = 2.0, window_s: float = 5.0) -> None:
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.window_s = window_s
        self.sysid: int | None = None
        self.compid: int | None = None
        self.last_heartbeat_s: float | None = None
        self.custom_mode: int | None = None
        self.armed = False
        self.system_status = "-"
        self.landed_state = 0
        self.battery_v: float | None = None
        self.battery_pct: int | None = None
        self.ctrl_type: int | None = None
        self.controller_label: str | None = None  # last 'Controller: X' heard
        self.vehicle_time_s: float | None = None
        self.vehicle_time_rx_s: float | None = None  # our clock when vehicle_time_s came
        self.pos_ned: tuple[float, float, float] | None = None
        self.vel_ned: tuple[float, float, float] | None = None
        self.attitude_deg: tuple[float, float, float] | None = None
        self.target_ned: tuple[float, float, float] | None = None
        self.servo_us: tuple[int, int, int, int] | None = None
        self.mission_seq: int | None = None
        self.mission_total: int | None = None
        self.mission_state: int | None = None
        self.reached: set[int] = set()
        self.home: tuple[float, float, float] | None = None
        self.gps: GpsStatus | None = None
        self.ekf: EkfStatus | None = None
        # (vehicle time s or None, our clock s) when the latest GPS / EKF report came
        self._gps_at: tuple[float | None, float] = (None, 0.0)
        self._ekf_at: tuple[float | None, float] = (None, 0.0)
        self.ever_connected = False
        self._quality = _Quality()

    # ---- identity ------------------------------------------------------------------

    def is_vehicle(self, msg: Message) -> bool:
        """True if ``msg`` comes from the tracked vehicle (the first non-GCS heartbeat)."""
        return (msg.get_srcSystem(), msg.get_srcComponent()) == (self.sysid, self.compid)

    @property
    def mode(self) -> str:
        """The vehicle's mode name ('-' before the first heartbeat)."""
        return mode_name(self.custom_mode) if self.custom_mode is not None else "-"

    def connected(self, now_s: float) -> bool:
        """A vehicle heartbeat arrived within ``heartbeat_timeout_s``."""
        return (self.last_heartbeat_s is not None
                and now_s - self.last_heartbeat_s <= self.heartbeat_timeout_s)

    # ---- messages ------------------------------------------------------------------

    def handle(self, msg: Message, now_s: float) -> None:
        """Fold one decoded message in (messages from other systems are ignored)."""
        kind = msg.get_type()
        if kind == "HEARTBEAT" and self.sysid is None and msg.type != MAV_TYPE_GCS:
            self.sysid, self.compid = msg.get_srcSystem(), msg.get_srcComponent()
        if not self.is_vehicle(msg):
            return
        self._quality.count(msg)
        handler = getattr(self, f"_on_{kind.lower()}", None)
        if handler is not None:
            handler(msg, now_s)
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None:
            t = boot_ms / 1000.0
            last = self.vehicle_time_s
            if last is None or t >= last or t < last - 2.0:  # later, or the vehicle restarted
                self.vehicle_time_s, self.vehicle_time_rx_s = t, now_s

    def _on_heartbeat(self, msg: Message, now_s: float) -> None:
        self.last_heartbeat_s = now_s
        self.ever_connected = True
        self.custom_mode = msg.custom_mode
        self.armed = bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
        entry = mavlink2.enums["MAV_STATE"].get(msg.system_status)
        self.system_status = entry.name.removeprefix("MAV_STATE_") if entry else "-"

    def _on_extended_sys_state(self, msg: Message, now_s: float) -> None:
        self.landed_state = msg.landed_state

    def _on_sys_status(self, msg: Message, now_s: float) -> None:
        if msg.voltage_battery != 65535:
            self.battery_v = msg.voltage_battery / 1000.0
        if msg.battery_remaining >= 0:
            self.battery_pct = msg.battery_remaining

    def _on_battery_status(self, msg: Message, now_s: float) -> None:
        cells = [v for v in msg.voltages if v != 65535]
        if cells:
            self.battery_v = sum(cells) / 1000.0
        if msg.battery_remaining >= 0:
            self.battery_pct = msg.battery_remaining

    def _on_local_position_ned(self, msg: Message, now_s: float) -> None:
        self.pos_ned = (msg.x, msg.y, msg.z)
        self.vel_ned = (msg.vx, msg.vy, msg.vz)

    def _on_attitude(self, msg: Message, now_s: float) -> None:
        self.attitude_deg = tuple(math.degrees(a) for a in (msg.roll, msg.pitch, msg.yaw))

    def _on_position_target_local_ned(self, msg: Message, now_s: float) -> None:
        if not msg.type_mask & 0b111:
            self.target_ned = (msg.x, msg.y, msg.z)

    def _on_servo_output_raw(self, msg: Message, now_s: float) -> None:
        self.servo_us = tuple(getattr(msg, f"servo{ch}_raw") for ch in SERVO_CHANNELS)

    def _on_mission_current(self, msg: Message, now_s: float) -> None:
        self.mission_seq = msg.seq
        self.mission_total = getattr(msg, "total", None)
        self.mission_state = getattr(msg, "mission_state", None)

    def _on_mission_item_reached(self, msg: Message, now_s: float) -> None:
        self.reached.add(msg.seq)

    def _on_home_position(self, msg: Message, now_s: float) -> None:
        self.home = (msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0)

    def _on_gps_raw_int(self, msg: Message, now_s: float) -> None:
        self.gps = decode_gps_raw_int(msg)
        self._gps_at = (self.vehicle_time_s, now_s)

    def _on_ekf_status_report(self, msg: Message, now_s: float) -> None:
        self.ekf = decode_ekf_status_report(msg)
        self._ekf_at = (self.vehicle_time_s, now_s)

    def _on_param_value(self, msg: Message, now_s: float) -> None:
        if msg.param_id == "CTRL_TYPE":
            self.ctrl_type = int(round(msg.param_value))

    def forget_mission_progress(self) -> None:
        """A new mission: no item reached yet."""
        self.reached.clear()

    # ---- derived -------------------------------------------------------------------

    def _rates(self, now_s: float) -> tuple[float, float]:
        q = self._quality
        if not q.samples or now_s - q.samples[-1][0] >= 0.1:
            q.samples.append((now_s, q.received, q.lost))
        while len(q.samples) > 2 and now_s - q.samples[1][0] >= self.window_s:
            q.samples.popleft()
        t0, r0, l0 = q.samples[0]
        span = q.samples[-1][0] - t0
        got, lost = q.samples[-1][1] - r0, q.samples[-1][2] - l0
        rate = got / span if span > 0.2 else 0.0
        loss = 100.0 * lost / (got + lost) if got + lost else 0.0
        return rate, loss

    def _stale(self, at: tuple[float | None, float], now_s: float) -> bool:
        """A report received at ``at`` is stale: the heartbeat is lost, or the vehicle's
        clock has run ``STALE_S`` past it (or back before it: the vehicle restarted);
        our clock stands in while no vehicle time is known."""
        if not self.connected(now_s):
            return True
        vehicle_at, rx_s = at
        if vehicle_at is not None and self.vehicle_time_s is not None:
            age = self.vehicle_time_s - vehicle_at
            return age < 0.0 or age > STALE_S
        return now_s - rx_s > STALE_S

    def nav_health(self, now_s: float) -> tuple[GpsStatus | None, EkfStatus | None]:
        """The latest GPS and EKF reports (None before the first), marked stale at
        ``now_s`` as ``_stale`` says."""
        gps, ekf = self.gps, self.ekf
        if gps is not None and self._stale(self._gps_at, now_s):
            gps = replace(gps, stale=True)
        if ekf is not None and self._stale(self._ekf_at, now_s):
            ekf = replace(ekf, stale=True)
        return gps, ekf

    def estimated_vehicle_time(self, now_s: float, speedup: float) -> float | None:
        """Vehicle time (s) now, extrapolated from the last stamp at ``speedup``."""
        if self.vehicle_time_s is None or self.vehicle_time_rx_s is None:
            return None
        return self.vehicle_time_s + (now_s - self.vehicle_time_rx_s) * speedup

    def snapshot(self, now_s: float, streaming: bool = False,
                 tlog_path: str | None = None) -> Snapshot:
        """An immutable Snapshot at ``now_s`` (this also advances the rate window)."""
        rate, loss = self._rates(now_s)
        age = None if self.last_heartbeat_s is None else now_s - self.last_heartbeat_s
        error = None
        if self.pos_ned is not None and self.target_ned is not None:
            error = math.dist(self.pos_ned, self.target_ned)
        gps, ekf = self.nav_health(now_s)
        return Snapshot(
            now_s=now_s, connected=self.connected(now_s), ever_connected=self.ever_connected,
            heartbeat_age_s=age, sysid=self.sysid, compid=self.compid, msg_rate_hz=rate,
            loss_pct=loss,
            mode=mode_name(self.custom_mode) if self.custom_mode is not None else "-",
            custom_mode=self.custom_mode, armed=self.armed, system_status=self.system_status,
            landed_state=LANDED_STATES.get(self.landed_state, str(self.landed_state)),
            battery_v=self.battery_v, battery_pct=self.battery_pct, ctrl_type=self.ctrl_type,
            controller_label=self.controller_label,
            vehicle_time_s=self.vehicle_time_s, pos_ned=self.pos_ned, vel_ned=self.vel_ned,
            attitude_deg=self.attitude_deg, target_ned=self.target_ned,
            tracking_error_m=error, servo_us=self.servo_us, mission_seq=self.mission_seq,
            mission_total=self.mission_total, mission_state=self.mission_state,
            reached=frozenset(self.reached), home=self.home, gps=gps, ekf=ekf,
            streaming=streaming,
            tlog_path=tlog_path,
        )
