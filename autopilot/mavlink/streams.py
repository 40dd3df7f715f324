"""Telemetry stream scheduling in simulated time (MAV_CMD_SET_MESSAGE_INTERVAL semantics).

The scheduler only says *which* messages are due; the vehicle builds and sends them.
Message names are pymavlink names ('ATTITUDE'); ``message_id`` / ``message_name`` map
to and from MAVLink message ids through the ardupilotmega dialect and the few messages
it lacks (``extra_messages``: PROTOCOL_VERSION).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.extra_messages import EXTRA_MESSAGES

_EPS_S = 1e-9  # float slack so a step landing exactly on a slot counts as on time

# Default rates, Hz (docs/vehicle/messages.md lists them). STATUSTEXT (events) and the
# on-change MISSION_CURRENT are sent by the vehicle outside the scheduler.
# EKF_STATUS_REPORT and VIBRATION (ArduPilot's EXTRA3 stream) and RC_CHANNELS (its RC_CHAN
# stream): ArduCopter's own SRn_* defaults are 0 Hz, and it streams them at the rate a
# ground station asks for with REQUEST_DATA_STREAM, which DroneKit's connect() (rate=4)
# and MAVProxy (streamrate 4) set to 4 Hz.  This vehicle ignores REQUEST_DATA_STREAM and
# streams without being asked, so it sends them at those 4 Hz.  RAW_IMU, SCALED_PRESSURE
# (its RAW_SENSORS stream) and SIMSTATE (SITL's) likewise, with realistic sensing only:
# with ideal sensing there are no sensors, and they are not sent.
DEFAULT_STREAM_HZ: Mapping[str, float] = MappingProxyType(
    {
        "HEARTBEAT": 1.0,
        "SYS_STATUS": 1.0,
        "SYSTEM_TIME": 1.0,
        "ATTITUDE": 20.0,
        "ATTITUDE_QUATERNION": 20.0,
        "LOCAL_POSITION_NED": 20.0,
        "GLOBAL_POSITION_INT": 10.0,
        "GPS_RAW_INT": 5.0,
        "VFR_HUD": 4.0,
        "BATTERY_STATUS": 1.0,
        "EXTENDED_SYS_STATE": 1.0,
        "HOME_POSITION": 1.0,
        "MISSION_CURRENT": 1.0,
        "POSITION_TARGET_LOCAL_NED": 10.0,
        "SERVO_OUTPUT_RAW": 10.0,
        "EKF_STATUS_REPORT": 4.0,
        "VIBRATION": 4.0,
        "RC_CHANNELS": 4.0,
        "FENCE_STATUS": 1.0,
        "RAW_IMU": 4.0,
        "SCALED_PRESSURE": 4.0,
        "SIMSTATE": 4.0,
    }
)


def message_id(name: str) -> int | None:
    """MAVLink message id for a pymavlink message name, or None if unknown."""
    for msg_id, cls in EXTRA_MESSAGES.items():
        if cls.msgname == name:
            return msg_id
    value = getattr(mavlink2, f"MAVLINK_MSG_ID_{name}", None)
    if not isinstance(value, int) or value not in mavlink2.mavlink_map:
        return None
    return value


def message_name(msg_id: int) -> str | None:
    """pymavlink message name for a MAVLink message id, or None if unknown."""
    cls = mavlink2.mavlink_map.get(int(msg_id)) or EXTRA_MESSAGES.get(int(msg_id))
    return None if cls is None else cls.msgname


class StreamScheduler:
    """Which telemetry messages are due, per stream, on the simulated clock.

    ``defaults_hz`` names the streamable messages and their default rates (0 means
    available but off by default). Each enabled stream is due at ``anchor + k *
    interval``: no drift accumulates, and a stream late by more than one interval skips
    the missed slots (it is sent once, then keeps its phase). A stream whose interval
    changes is due at the next ``due`` call and re-anchors there.
    """

    def __init__(self, defaults_hz: Mapping[str, float]) -> None:
        self._default_s: dict[str, float | None] = {}
        for name, hz in defaults_hz.items():
            if message_id(name) is None:
                raise ValueError(f"unknown MAVLink message {name!r}")
            if not math.isfinite(hz) or hz < 0:
                raise ValueError(f"{name}: rate must be finite and >= 0 Hz, got {hz}")
            self._default_s[name] = 1.0 / hz if hz > 0 else None
        self._interval_s: dict[str, float | None] = dict(self._default_s)
        # per enabled stream once anchored: (anchor s, slot count k, next slot s)
        self._slots: dict[str, tuple[float, int, float]] = {}
        self._min_interval_s: float | None = None  # min_interval_s, until a rate changes

    @property
    def names(self) -> tuple[str, ...]:
        """Streamable message names."""
        return tuple(self._default_s)

    def supports(self, name: str) -> bool:
        """True if ``name`` is a stream this scheduler can pace."""
        return name in self._default_s

    def due(self, now_s: float) -> list[str]:
        """Names of enabled streams due at ``now_s`` (each at most once per call)."""
        out: list[str] = []
        slots_of = self._slots
        late = now_s + _EPS_S
        for name, interval in self._interval_s.items():
            if interval is None:
                continue
            slot = slots_of.get(name)
            if slot is None or now_s < slot[0]:  # first call, or the clock went back
                slots_of[name] = (now_s, 1, now_s + 1 * interval)
                out.append(name)
                continue
            anchor, k, next_s = slot  # next_s is anchor + k * interval
            if late >= next_s:
                out.append(name)
                # next slot strictly after now_s, keeping the phase
                k = max(k + 1, math.floor((late - anchor) / interval) + 1)
                slots_of[name] = (anchor, k, anchor + k * interval)
        return out

    def set_interval(self, name: str, interval_us: float) -> bool:
        """Apply SET_MESSAGE_INTERVAL: -1 disable, 0 default rate, >0 interval in us.

        Returns False (and changes nothing) for a message this scheduler cannot stream
        or an interval that is not -1, 0 or a positive finite number.
        """
        if name not in self._default_s or not math.isfinite(interval_us):
            return False
        if interval_us == -1:
            new: float | None = None
        elif interval_us == 0:
            new = self._default_s[name]
        elif interval_us > 0:
            new = interval_us * 1e-6
        else:
            return False
        self._interval_s[name] = new
        self._slots.pop(name, None)
        self._min_interval_s = None
        return True

    def min_interval_s(self) -> float:
        """Shortest interval (s) of any enabled stream, in the whole microseconds that
        ``interval_us`` reports (inf if none); kept until a rate changes (the real-time
        loop asks several times a pass)."""
        if self._min_interval_s is None:
            best = math.inf
            for name in self._default_s:
                us = self.interval_us(name)
                if us > 0:
                    best = min(best, us * 1e-6)
            self._min_interval_s = best
        return self._min_interval_s

    def set_interval_by_id(self, msg_id: int, interval_us: float) -> bool:
        """``set_interval`` by MAVLink message id (False for an unknown id)."""
        name = message_name(msg_id)
        return name is not None and self.set_interval(name, interval_us)

    def interval_us(self, name: str) -> int:
        """MESSAGE_INTERVAL.interval_us: -1 disabled, 0 not available, >0 interval in us."""
        if name not in self._default_s:
            return 0
        interval = self._interval_s[name]
        return -1 if interval is None else max(1, round(interval * 1e6))

    def interval_us_by_id(self, msg_id: int) -> int:
        """``interval_us`` by MAVLink message id (0 for an unknown id)."""
        name = message_name(msg_id)
        return 0 if name is None else self.interval_us(name)
