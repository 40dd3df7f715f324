"""Seeded hostile MAVLink datagrams for fuzzing the vehicle (see ``Fuzzer``).

What the fuzzer may send.  It must not send what the vehicle would rightly obey: a valid
"land", mode change, setpoint, guided "go to", stream-rate change or parameter change
would move the vehicle (or silence the telemetry a test watches) and be correct
behaviour.  So random well-formed messages that a vehicle acts on - SET_MODE,
SET_POSITION_TARGET_*, COMMAND_LONG/INT with a state-changing command, MISSION_ITEM(_INT)
with current 2/3, PARAM_SET of a real parameter - are filtered out when addressed to the
vehicle (target_system 0 or 1); addressed elsewhere they stay in and must be ignored.
The same state-changing messages are then sent on purpose with fields the vehicle must
refuse (NaN, inf, out of range, unknown mode): they must change nothing.  Everything else
(reads, unknown commands such as reboot, mission uploads, heartbeats, FTP, garbage) goes.

What counts as state-changing, which parameters exist, their ranges and the modes come
from the specification (the manual's command list and its parameter and mode tables,
``docs/vehicle/``), never from the code under test.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

# The expectations below come from the vehicle's specification (the manual's pages
# docs/vehicle/commands.md, parameters.md and modes.md, MAVLink's common.xml), not from
# the code under test: the fuzzer must not share a mistake with what it checks.  The
# parameter names, ranges and modes are read from the manual's tables, so the fuzz run
# checks the code against what the manual promises.
C = mavlink2
VEHICLE_DOCS = Path(__file__).resolve().parents[2] / "docs" / "vehicle"
PARAMETERS_PAGE = VEHICLE_DOCS / "parameters.md"
MODES_PAGE = VEHICLE_DOCS / "modes.md"
PARAMETERS_HEADING = "## The parameter table"
MODES_HEADING = "## The modes (HEARTBEAT custom_mode)"
STATE_COMMANDS = frozenset({  # docs "Commands": the ones that change the vehicle
    C.MAV_CMD_COMPONENT_ARM_DISARM, C.MAV_CMD_NAV_TAKEOFF, C.MAV_CMD_NAV_LAND,
    C.MAV_CMD_NAV_RETURN_TO_LAUNCH, C.MAV_CMD_MISSION_START, C.MAV_CMD_DO_SET_MODE,
    C.MAV_CMD_DO_REPOSITION, C.MAV_CMD_SET_MESSAGE_INTERVAL,  # may silence a stream
    C.MAV_CMD_DO_SET_MISSION_CURRENT,
})
CHANNELS = ("X", "Y", "Z", "ROLL", "PITCH", "YAW")  # docs: "CH = X, Y, Z, ROLL, ..."
INTEGER_PARAMS = frozenset({"CTRL_TYPE", "FS_GCS_ENABLE", "DISARM_DELAY", "ARMING_CHECK",
                            "RTL_LOIT_TIME", "FENCE_ENABLE", "FENCE_TYPE", "FENCE_ACTION",
                            "RALLY_INCL_HOME"})
"""Whole-number parameters (ArduPilot's types for the ones it has)."""


def spec_table(heading: str, text: str) -> list[list[str]]:
    """The rows (cells stripped, code quotes removed) of the first table under
    ``heading`` in ``text``."""
    body = text.split(heading, 1)[1]
    rows: list[list[str]] = []
    for line in body.splitlines()[1:]:
        if line.startswith("|"):
            rows.append([c.strip().strip("`") for c in line.strip("|").split("|")])
        elif rows:
            break
    return rows[2:]  # past the header and the rule


def spec_param_ranges(text: str | None = None) -> dict[str, tuple[float, float]]:
    """Parameter name -> (min, max) from the manual's parameter table
    ("PID_<CH>_KP/KI/KD" expanded); ``text`` defaults to docs/vehicle/parameters.md."""
    text = text if text is not None else PARAMETERS_PAGE.read_text()
    ranges = {}
    for name, _default, span, *_ in spec_table(PARAMETERS_HEADING, text):
        lo, hi = (float(v) for v in span.split(".."))
        head, _, terms = name.replace("<CH>", "{ch}").rpartition("_")
        for ch in CHANNELS if "<CH>" in name else ("",):
            for term in terms.split("/"):
                ranges[f"{head.format(ch=ch)}_{term}" if head else term] = (lo, hi)
    return ranges


def spec_modes(text: str | None = None) -> frozenset[int]:
    """The custom_mode numbers of the manual's mode table; ``text`` defaults to
    docs/vehicle/modes.md."""
    text = text if text is not None else MODES_PAGE.read_text()
    return frozenset(int(n) for row in spec_table(MODES_HEADING, text)
                     for n in row[0].split(","))


PARAM_RANGES = spec_param_ranges()
PARAM_NAMES = frozenset(PARAM_RANGES)
MODES = spec_modes()

MOVING_TYPES = frozenset({"SET_MODE", "SET_POSITION_TARGET_LOCAL_NED",
                          "SET_POSITION_TARGET_GLOBAL_INT"})
HANDLED_TYPES = ("COMMAND_LONG", "COMMAND_INT", "PARAM_SET", "PARAM_REQUEST_READ",
                 "PARAM_REQUEST_LIST", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM",
                 "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_REQUEST",
                 "MISSION_ACK", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "HEARTBEAT",
                 "PING", "TIMESYNC", "FILE_TRANSFER_PROTOCOL", "REQUEST_DATA_STREAM",
                 *MOVING_TYPES)
INT_RANGES = {"uint8_t": (0, 2**8 - 1), "int8_t": (-(2**7), 2**7 - 1),
              "uint16_t": (0, 2**16 - 1), "int16_t": (-(2**15), 2**15 - 1),
              "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1),
              "uint64_t": (0, 2**64 - 1), "int64_t": (-(2**63), 2**63 - 1)}
FLOAT_MAX = {"float": 3.4e38, "double": 1.7e308}
BAD_MODES = tuple(m for m in (1, 7, 8, 10, 11, 12, 13, 14, 15, 18, 42, 2**24)
                  if m not in MODES)
"""Mode numbers the manual's mode table does not list (and nonsense)."""


def refused_by_spec(name: str, value: float) -> bool:
    """True if the manual's parameter table rules ``value`` out for ``name``."""
    lo, hi = PARAM_RANGES[name]
    if not math.isfinite(value) or not lo <= value <= hi:
        return True
    return name in INTEGER_PARAMS and value != int(value)


def bad_param(rng: np.random.Generator) -> tuple[str, float]:
    """A real parameter and a value the manual rules out for it."""
    names = sorted(PARAM_RANGES)
    name = names[int(rng.integers(len(names)))]
    lo, hi = PARAM_RANGES[name]
    span = max(hi - lo, 1.0)
    choices = [lo - span * float(rng.uniform(0.001, 10.0)), hi + span * float(rng.uniform(
        0.001, 10.0)), math.nan, math.inf, -math.inf]
    if name in INTEGER_PARAMS:
        choices += [lo + 0.5, hi + 1.0, lo - 1.0]  # the next whole numbers out of range
    return name, choices[int(rng.integers(len(choices)))]


class Fuzzer:
    """Seeded hostile datagrams: garbage, random messages, corrupted and refusable ones."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.classes = sorted(mavlink2.mavlink_map.values(), key=lambda c: c.id)
        self.handled = [c for c in self.classes if c.msgname in HANDLED_TYPES]
        self.commands = sorted(mavlink2.enums["MAV_CMD"])
        self.kinds = {"garbage": 0, "random": 0, "filtered": 0, "corrupt": 0, "refusable": 0}

    # -- values ----------------------------------------------------------------------

    def _int(self, lo: int, hi: int) -> int:
        if self.rng.random() < 0.3:
            return (lo, hi, 0, 1)[int(self.rng.integers(4))] if lo <= 0 else lo
        return lo + int.from_bytes(self.rng.bytes(8), "little") % (hi - lo + 1)

    def _float(self, ftype: str) -> float:
        r = self.rng.random()
        if r < 0.3:
            return (math.nan, math.inf, -math.inf)[int(self.rng.integers(3))]
        if r < 0.4:
            return FLOAT_MAX[ftype] * (1 if self.rng.random() < 0.5 else -1)
        return float(self.rng.normal() * 10.0 ** int(self.rng.integers(-3, 8)))

    def _field(self, cls, name: str, ftype: str, length: int):
        if name == "target_system":
            return (0, 1, 1, self._int(2, 255))[int(self.rng.integers(4))]
        if name == "target_component":
            return (0, 1, self._int(2, 255))[int(self.rng.integers(3))]
        if name == "command" and not length and self.rng.random() < 0.7:
            return int(self.commands[int(self.rng.integers(len(self.commands)))])
        if ftype == "char":
            return self.rng.bytes(int(self.rng.integers(0, max(length, 1) + 1)))
        one = (lambda: self._float(ftype)) if ftype in FLOAT_MAX else (
            lambda: self._int(*INT_RANGES[ftype]))
        return [one() for _ in range(length)] if length else one()

    def random_message(self):
        pool = self.handled if self.rng.random() < 0.6 else self.classes
        cls = pool[int(self.rng.integers(len(pool)))]
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        values = [self._field(cls, n, t, lengths[n])
                  for n, t in zip(cls.fieldnames, cls.fieldtypes, strict=True)]
        return cls(*values)

    def _pack(self, msg) -> bytes:
        src = (self._int(2, 254), self._int(0, 255))
        mav = mavlink2.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
        mav.seq = self._int(0, 255)
        if msg.id < 256 and self.rng.random() < 0.1:
            try:
                return msg.pack(mav, force_mavlink1=True)
            except struct.error:
                pass  # no MAVLink 1 form
        return msg.pack(mav)

    # -- packets ---------------------------------------------------------------------

    def refusable(self):
        """A state-changing message to this vehicle with a field it must refuse."""
        rng, m, c = self.rng, mavlink2.MAVLink(None), mavlink2
        bad = (math.nan, math.inf, -math.inf)[int(rng.integers(3))]
        far = float(rng.choice([1, -1]) * rng.uniform(1.1e4, 1e9))
        mode = BAD_MODES[int(rng.integers(len(BAD_MODES)))]
        name, value = bad_param(rng)
        p = [float(rng.normal()) for _ in range(11)]  # x y z vx vy vz afx afy afz yaw rate
        k = int(rng.integers(len(p)))
        with_bad = [bad if i == k else v for i, v in enumerate(p)]
        choices = [
            lambda: m.set_position_target_local_ned_encode(0, 1, 1, c.MAV_FRAME_LOCAL_NED, 0,
                                                           *with_bad),
            lambda: m.set_position_target_local_ned_encode(0, 1, 1, c.MAV_FRAME_LOCAL_NED, 0,
                                                           far, 0, -5, *p[:8]),
            lambda: m.set_position_target_global_int_encode(
                0, 1, 1, c.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0, int(rng.choice([-1, 1])
                                                                    * 95e7), 0, 5.0, *p[:8]),
            lambda: m.set_position_target_global_int_encode(
                0, 1, 1, c.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0, 473977420, 85455940, bad,
                *p[:8]),
            lambda: m.command_long_encode(1, 1, c.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0,
                                          (bad, -5.0, 2e3)[int(rng.integers(3))]),
            lambda: m.command_long_encode(1, 1, c.MAV_CMD_DO_SET_MODE, 0,
                                          (1.0, bad)[int(rng.integers(2))],
                                          (float(mode), bad)[int(rng.integers(2))],
                                          0, 0, 0, 0, 0),
            lambda: m.command_long_encode(1, 1, c.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                          (bad, 2.0, -1.0, 0.5)[int(rng.integers(4))],
                                          0, 0, 0, 0, 0, 0),
            lambda: m.command_long_encode(1, 1, c.MAV_CMD_DO_REPOSITION, 0, -1, 1, 0, 0,
                                          float(rng.choice([-1, 1]) * 95.0), 8.5, 10.0),
            lambda: m.command_long_encode(1, 1, c.MAV_CMD_DO_REPOSITION, 0, -1, 1, 0, 0,
                                          47.3977, 8.5456, (math.inf, -math.inf)[
                                              int(rng.integers(2))]),
            lambda: m.command_int_encode(1, 1, (1, 3)[int(rng.integers(2))],
                                         c.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, 0,
                                         2_000_000_000, 85455940, 10.0),
            lambda: m.set_mode_encode(1, (c.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0)[
                int(rng.integers(2))], mode if mode < 2**24 else 99),
            lambda: m.param_set_encode(1, 1, name.encode(), value, c.MAV_PARAM_TYPE_REAL32),
            lambda: m.mission_item_int_encode(1, 1, 0, c.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                              c.MAV_CMD_NAV_WAYPOINT, 2, 1, 0, 0, 0, 0,
                                              int(rng.choice([-1, 1]) * 95e7), 0, 5.0, 0),
            lambda: m.mission_item_int_encode(1, 1, 0, c.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                              c.MAV_CMD_NAV_WAYPOINT, 2, 1, 0, 0, 0, 0,
                                              473977420, 85455940, bad, 0),
        ]
        return choices[int(rng.integers(len(choices)))]()

    def packet(self) -> bytes:
        """One datagram (sometimes several packets in it)."""
        parts = [self._one() for _ in range(1 if self.rng.random() < 0.8 else
                                            int(self.rng.integers(2, 6)))]
        return b"".join(parts)

    def _one(self) -> bytes:
        r = self.rng.random()
        if r < 0.2:
            self.kinds["garbage"] += 1
            head = bytes([0xFD]) if self.rng.random() < 0.5 else b""
            return head + self.rng.bytes(int(self.rng.integers(1, 300)))
        if r < 0.35:
            self.kinds["refusable"] += 1
            return self._pack(self.refusable())
        msg = self.random_message()
        while moves_the_vehicle(msg):
            self.kinds["filtered"] += 1
            msg = self.random_message()
        data = self._pack(msg)
        if r < 0.45:
            self.kinds["corrupt"] += 1
            buf = bytearray(data)
            for _ in range(int(self.rng.integers(1, 4))):
                buf[int(self.rng.integers(1, len(buf)))] = int(self.rng.integers(256))
            return bytes(buf[:int(self.rng.integers(1, len(buf) + 1))])
        self.kinds["random"] += 1
        return data


def moves_the_vehicle(msg) -> bool:
    """True for a message this vehicle would rightly act on (see the comment above)."""
    if getattr(msg, "target_system", 0) not in (0, 1):
        return False
    kind = msg.get_type()
    if kind in MOVING_TYPES:
        return True
    if kind in ("COMMAND_LONG", "COMMAND_INT"):
        return msg.command in STATE_COMMANDS
    if kind in ("MISSION_ITEM", "MISSION_ITEM_INT"):
        return msg.current in (2, 3)
    if kind == "PARAM_SET":
        name = msg.param_id
        if isinstance(name, bytes):
            name = name.decode("ascii", errors="replace")
        name = name.rstrip("\x00")
        return name in PARAM_NAMES
    return False
