"""A flown track rebuilt from telemetry (a .tlog or the live message stream), and its
tracking metrics.

The reference is what the vehicle reports it is tracking: POSITION_TARGET_LOCAL_NED
(its navigator's reference in AUTO, the GCS's streamed curve in GUIDED), interpolated
onto the LOCAL_POSITION_NED samples by ``time_boot_ms``. So the metrics measure how
well the vehicle tracked the reference it was given, whoever planned it, and they work
for any mission, downloaded or foreign, without re-running a navigator on the GCS
(which could not know the vehicle's exact item-switch times). Times are the vehicle's
clock (s), so the numbers do not depend on ``--speedup``.

Metrics use ``autopilot.metrics.tracking.tracking_metrics`` (the code of ``autopilot fly``), over
the armed part of the flight. Telemetry carries no commanded roll and pitch, so the
ITAE sums four channels (x, y, z, yaw) instead of the paper's six; rms and max are the
3-D position error as in ``autopilot fly``. The reference altitude is clamped at the
ground as ``FlightRecord.errors`` does.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.metrics.tracking import tracking_metrics
from gcs.files.tlog import read_tlog

Message = mavlink2.MAVLink_message
ARMED = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED


@dataclass
class FlightTrack:
    """Samples at LOCAL_POSITION_NED times: (n,) or (n, 3) arrays, NED metres, radians."""

    t_s: np.ndarray
    pos_ned: np.ndarray
    ref_ned: np.ndarray
    ref_yaw_rad: np.ndarray
    euler_rad: np.ndarray
    armed: np.ndarray

    def armed_part(self) -> FlightTrack:
        """The last flight: the last run of samples taken while armed (the whole track if
        it was never armed)."""
        idx = np.flatnonzero(self.armed)
        if len(idx) == 0:
            return self
        end = int(idx[-1]) + 1
        gaps = np.flatnonzero(~self.armed[:end])
        start = int(gaps[-1]) + 1 if len(gaps) else 0
        sl = slice(start, end)
        return FlightTrack(self.t_s[sl], self.pos_ned[sl], self.ref_ned[sl],
                           self.ref_yaw_rad[sl], self.euler_rad[sl], self.armed[sl])

    def errors(self) -> np.ndarray:
        """(n, 4) absolute errors: x, y, z (m), yaw (rad)."""
        ref = self.ref_ned.copy()
        ref[:, 2] = np.minimum(ref[:, 2], 0.0)
        e = np.empty((len(self.t_s), 4))
        e[:, 0:3] = np.abs(ref - self.pos_ned)
        dyaw = self.ref_yaw_rad - self.euler_rad[:, 2]
        e[:, 3] = np.abs((dyaw + math.pi) % (2 * math.pi) - math.pi)
        return e


def _interp(t: np.ndarray, ts: list[float], values: list[tuple[float, ...]],
            width: int) -> np.ndarray:
    if not ts:
        return np.full((len(t), width), np.nan)
    tt = np.asarray(ts)
    vv = np.asarray(values, dtype=float).reshape(len(ts), width)
    order = np.argsort(tt, kind="stable")
    tt, vv = tt[order], vv[order]
    return np.column_stack([np.interp(t, tt, vv[:, k]) for k in range(width)])


def track_from_messages(messages: Iterable[Message], sysid: int | None = None) -> FlightTrack:
    """Rebuild the track from the vehicle's messages (the first non-GCS heartbeat's
    source, of system ``sysid`` if given; others ignored). A vehicle restart (time going
    backwards) starts over."""
    source: tuple[int, int] | None = None
    armed = False
    pos_t: list[float] = []
    pos: list[tuple[float, float, float]] = []
    arm: list[bool] = []
    ref_t: list[float] = []
    ref: list[tuple[float, float, float, float]] = []
    att_t: list[float] = []
    att: list[tuple[float, float, float]] = []
    for msg in messages:
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if source is None and kind == "HEARTBEAT" and msg.type != mavlink2.MAV_TYPE_GCS \
                and (sysid is None or src[0] == sysid):
            source = src
        if src != source:
            continue
        if kind == "HEARTBEAT":
            armed = bool(msg.base_mode & ARMED)
        elif kind == "LOCAL_POSITION_NED":
            t = msg.time_boot_ms / 1000.0
            if pos_t and t < pos_t[-1] - 1.0:
                pos_t, pos, arm, ref_t, ref, att_t, att = [], [], [], [], [], [], []
            if pos_t and t <= pos_t[-1]:
                continue
            pos_t.append(t)
            pos.append((msg.x, msg.y, msg.z))
            arm.append(armed)
        elif kind == "POSITION_TARGET_LOCAL_NED" and not msg.type_mask & 0b111:
            ref_t.append(msg.time_boot_ms / 1000.0)
            ref.append((msg.x, msg.y, msg.z, msg.yaw))
        elif kind == "ATTITUDE":
            att_t.append(msg.time_boot_ms / 1000.0)
            att.append((msg.roll, msg.pitch, msg.yaw))
    t = np.asarray(pos_t, dtype=float)
    p = np.asarray(pos, dtype=float).reshape(len(pos_t), 3)
    r = _interp(t, ref_t, ref, 4)
    if not ref_t:
        r[:, 0:3] = p
        r[:, 3] = 0.0
    e = _interp(t, att_t, att, 3) if att_t else np.zeros((len(t), 3))
    return FlightTrack(t, p, r[:, 0:3], r[:, 3], e, np.asarray(arm, dtype=bool))


def load_tlog_track(path: str | Path, sysid: int | None = None) -> FlightTrack:
    """The track recorded in a .tlog file (of vehicle ``sysid``: the first one if None)."""
    return track_from_messages((msg for _wall, msg in read_tlog(path)), sysid)


def flight_metrics(track: FlightTrack) -> dict[str, float]:
    """rms/max position error (m) and ITAE (x, y, z, yaw) over the armed part."""
    part = track.armed_part()
    if len(part.t_s) < 2:
        return {"rms_error_m": math.nan, "max_error_m": math.nan, "itae": math.nan}
    return tracking_metrics(part.t_s - part.t_s[0], part.errors())
