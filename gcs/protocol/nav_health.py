"""The vehicle's GPS fix and filter (EKF) health, decoded from GPS_RAW_INT and
EKF_STATUS_REPORT, and judged as ArduPilot's ground stations judge them. No I/O.

GPS: the fix type by MAVLink's GPS_FIX_TYPE ("No GPS", "No Fix", "2D", "3D", "DGPS",
"RTK float", "RTK fixed", ...); a 3D fix or better is ok, a 2D fix a warning, no fix bad.

EKF: each variance (ArduPilot sends the square root of the innovation test ratio, so 1.0
is the gate) is good below ``VARIANCE_WARN`` (0.5), a warning from there and bad from
``VARIANCE_BAD`` (0.8: FS_EKF_THRESH's default, where ArduCopter's EKF failsafe counts a
variance as over its threshold). The flags say when the filter has no absolute
horizontal position (EKF_POS_HORIZ_ABS clear: bad; only EKF_PRED_POS_HORIZ_ABS set, as on
the ground before GPS alignment: a warning), no attitude (bad), a GPS glitch (a warning)
or that it is not initialised yet.

Levels are the strings ``LEVEL_OK``, ``LEVEL_WARNING``, ``LEVEL_BAD`` and ``LEVEL_NONE``
(no data: nothing heard yet, or stale).
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

Message = mavlink2.MAVLink_message

LEVEL_OK, LEVEL_WARNING, LEVEL_BAD, LEVEL_NONE = "ok", "warning", "bad", "none"
_RANK = {LEVEL_NONE: 0, LEVEL_OK: 1, LEVEL_WARNING: 2, LEVEL_BAD: 3}

STALE_S = 3.0
"""Vehicle seconds without a GPS_RAW_INT (or EKF_STATUS_REPORT) after which it is stale."""

FIX_NAMES: dict[int, str] = {
    mavlink2.GPS_FIX_TYPE_NO_GPS: "No GPS",
    mavlink2.GPS_FIX_TYPE_NO_FIX: "No Fix",
    mavlink2.GPS_FIX_TYPE_2D_FIX: "2D",
    mavlink2.GPS_FIX_TYPE_3D_FIX: "3D",
    mavlink2.GPS_FIX_TYPE_DGPS: "DGPS",
    mavlink2.GPS_FIX_TYPE_RTK_FLOAT: "RTK float",
    mavlink2.GPS_FIX_TYPE_RTK_FIXED: "RTK fixed",
    mavlink2.GPS_FIX_TYPE_STATIC: "Static",
    mavlink2.GPS_FIX_TYPE_PPP: "PPP",
}
"""GPS_FIX_TYPE value -> the name a ground station shows."""

UINT16_UNKNOWN = 65535
SATS_UNKNOWN = 255

VARIANCE_WARN = 0.5
VARIANCE_BAD = 0.8
VARIANCE_FIELDS: tuple[tuple[str, str], ...] = (
    ("velocity", "velocity_variance"),
    ("pos_horiz", "pos_horiz_variance"),
    ("pos_vert", "pos_vert_variance"),
    ("compass", "compass_variance"),
    ("terrain", "terrain_alt_variance"),
)
"""(short name, EKF_STATUS_REPORT field) of the variances judged."""

EKF_ATTITUDE = mavlink2.EKF_ATTITUDE                          # 1
EKF_POS_HORIZ_ABS = mavlink2.EKF_POS_HORIZ_ABS                # 16
EKF_PRED_POS_HORIZ_ABS = mavlink2.EKF_PRED_POS_HORIZ_ABS      # 512
EKF_UNINITIALIZED = mavlink2.EKF_UNINITIALIZED                # 1024
EKF_GPS_GLITCHING = mavlink2.EKF_GPS_GLITCHING                # 32768


def worst(*levels: str) -> str:
    """The most serious of ``levels`` (bad > warning > ok > none)."""
    return max(levels, key=_RANK.__getitem__, default=LEVEL_NONE)


def variance_level(value: float) -> str:
    """ok below 0.5, warning from 0.5, bad from 0.8 (module docstring)."""
    if not value < VARIANCE_BAD:  # NaN is bad too
        return LEVEL_BAD
    return LEVEL_WARNING if value >= VARIANCE_WARN else LEVEL_OK


def fmt_variance(value: float) -> str:
    """A variance with two significant figures or so: 0.62, 1.1, 12."""
    if value < 1.0:
        return f"{value:.2f}"
    return f"{value:.1f}" if value < 10.0 else f"{value:.0f}"


@dataclass(frozen=True)
class GpsStatus:
    """GPS_RAW_INT decoded: ``hdop`` is unitless (eph / 100), ``h_acc_m`` / ``v_acc_m``
    the receiver's position accuracies (m); None where the vehicle says unknown.
    ``stale``: no GPS_RAW_INT for ``STALE_S`` of vehicle time (or the link is lost)."""

    fix_type: int
    satellites: int | None = None
    hdop: float | None = None
    vdop: float | None = None
    h_acc_m: float | None = None
    v_acc_m: float | None = None
    stale: bool = False

    @property
    def fix_name(self) -> str:
        """MAVLink's GPS_FIX_TYPE name ('3D'), or 'fix type N' for a value it lacks."""
        return FIX_NAMES.get(self.fix_type, f"fix type {self.fix_type}")

    @property
    def has_fix(self) -> bool:
        """A 2D fix or better."""
        return self.fix_type >= mavlink2.GPS_FIX_TYPE_2D_FIX

    @property
    def level(self) -> str:
        """none if stale; ok for 3D or better, warning for 2D, bad without a fix."""
        if self.stale:
            return LEVEL_NONE
        if self.fix_type >= mavlink2.GPS_FIX_TYPE_3D_FIX:
            return LEVEL_OK
        return LEVEL_WARNING if self.has_fix else LEVEL_BAD

    @property
    def summary(self) -> str:
        """'3D fix, 10 sats, hdop 0.8', 'No GPS', 'No Fix, 3 sats', or 'no data'."""
        if self.stale:
            return "no data"
        name = self.fix_name
        parts = [f"{name} fix" if name in ("2D", "3D") else name]
        if self.satellites is not None and (self.has_fix or self.satellites > 0):
            parts.append(f"{self.satellites} sats")
        if self.hdop is not None and self.has_fix:
            parts.append(f"hdop {self.hdop:.1f}")
        return ", ".join(parts)


def _accuracy_m(msg: Message, field: str) -> float | None:
    mm = getattr(msg, field, 0)  # a MAVLink 2 extension: 0 when absent or unknown
    return mm / 1000.0 if mm else None


def decode_gps_raw_int(msg: Message) -> GpsStatus:
    """A GpsStatus from one GPS_RAW_INT."""
    sats = None if msg.satellites_visible == SATS_UNKNOWN else int(msg.satellites_visible)
    hdop = None if msg.eph == UINT16_UNKNOWN else msg.eph / 100.0
    vdop = None if msg.epv == UINT16_UNKNOWN else msg.epv / 100.0
    return GpsStatus(int(msg.fix_type), sats, hdop, vdop, _accuracy_m(msg, "h_acc"),
                     _accuracy_m(msg, "v_acc"))


@dataclass(frozen=True)
class EkfStatus:
    """EKF_STATUS_REPORT decoded: the flags and the variances by short name (see
    ``VARIANCE_FIELDS``). ``stale`` as for GpsStatus."""

    flags: int
    variances: tuple[tuple[str, float], ...]
    stale: bool = False

    def variance(self, name: str) -> float:
        """One variance by short name ('velocity', 'pos_horiz', ...); KeyError if unknown."""
        return dict(self.variances)[name]

    @property
    def initialising(self) -> bool:
        """EKF_UNINITIALIZED set: the filter has not started (the vehicle is booting)."""
        return bool(self.flags & EKF_UNINITIALIZED)

    @property
    def position(self) -> str:
        """'absolute' (EKF_POS_HORIZ_ABS), 'predicted' (only EKF_PRED_POS_HORIZ_ABS) or
        'none': the filter's absolute horizontal position."""
        if self.flags & EKF_POS_HORIZ_ABS:
            return "absolute"
        return "predicted" if self.flags & EKF_PRED_POS_HORIZ_ABS else "none"

    def problems(self) -> tuple[tuple[str, str], ...]:
        """(level, text) of each thing not ok: variances from 0.5 up, worst first, then
        what the flags lack."""
        if self.stale or self.initialising:
            return ()
        out = [(variance_level(v), f"{name} {fmt_variance(v)}")
               for name, v in sorted(self.variances, key=lambda nv: -nv[1])
               if variance_level(v) != LEVEL_OK]
        if not self.flags & EKF_ATTITUDE:
            out.append((LEVEL_BAD, "no attitude"))
        if self.position == "none":
            out.append((LEVEL_BAD, "no position"))
        elif self.position == "predicted":
            out.append((LEVEL_WARNING, "position predicted only"))
        if self.flags & EKF_GPS_GLITCHING:
            out.append((LEVEL_WARNING, "GPS glitching"))
        return tuple(out)

    @property
    def level(self) -> str:
        """none if stale; warning while initialising; else the worst problem (ok if
        none)."""
        if self.stale:
            return LEVEL_NONE
        if self.initialising:
            return LEVEL_WARNING
        return worst(LEVEL_OK, *(level for level, _ in self.problems()))

    @property
    def summary(self) -> str:
        """'ok', 'warning: pos_horiz 0.62', 'bad: velocity 1.1, no position',
        'initialising' or 'no data'."""
        if self.stale:
            return "no data"
        if self.initialising:
            return "initialising"
        problems = self.problems()
        if not problems:
            return "ok"
        return f"{self.level}: " + ", ".join(text for _, text in problems)


def decode_ekf_status_report(msg: Message) -> EkfStatus:
    """An EkfStatus from one EKF_STATUS_REPORT."""
    return EkfStatus(int(msg.flags),
                     tuple((name, float(getattr(msg, field))) for name, field in VARIANCE_FIELDS))
