"""Flying a guided leg (a Lissajous curve) by streaming position targets, I/O-free.

``GuidedLegRunner`` is driven by the link: ``step(now_s, vehicle_now_s, mode, mode_rx_s)``
with the GCS clock, the estimated vehicle clock, the vehicle's mode name and when that
heartbeat arrived. It sends through two callables the link gives it: ``send(msg)`` and
``command(label, id, params, on_done)``.

Sequence (see ``gcs.files.mission_plan``): switch to GUIDED (the vehicle holds at the
curve's first point, where AUTO brought it); once that is acknowledged, stream
SET_POSITION_TARGET_LOCAL_NED (position, velocity, acceleration, yaw, yaw rate of the
leg's ``LissajousCurve``, time 0 at the acknowledgement) every ``1/rate_hz`` s of *vehicle*
time, sampled ``lead_s`` ahead of the estimated vehicle time (default 0: the vehicle
anchors a target at its arrival and moves it on with its velocity until the next, so
the best sample is "now"); the last target is the curve's end, at rest, where the
vehicle holds while the runner sets the mission's current item to ``resume_seq``
(MAV_CMD_DO_SET_MISSION_CURRENT) and switches back to AUTO. Vehicle time, not wall
time, paces the stream, so it works at any ``--speedup``. If someone else changes the
mode while the curve is being flown, the runner stops (state 'aborted', seen in a
heartbeat newer than the start of streaming) and leaves the vehicle alone.

``ClockEstimate`` tracks vehicle time (``time_boot_ms``) against the GCS clock and
extrapolates it, with the vehicle's speed-up measured from the two.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.files.mission_plan import GuidedLeg
from gcs.protocol.command_client import CommandHandle
from gcs.protocol.vehicle_state import MODE_NUMBERS

Message = mavlink2.MAVLink_message
FRAME_LOCAL_NED = mavlink2.MAV_FRAME_LOCAL_NED
CMD_DO_SET_MODE = mavlink2.MAV_CMD_DO_SET_MODE
CMD_DO_SET_MISSION_CURRENT = 224
CUSTOM_MODE_FLAG = float(mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
CommandFn = Callable[[str, int, tuple[float, ...], Callable[[CommandHandle], None]], object]


class ClockEstimate:
    """Vehicle time as a function of the GCS clock: last stamp + elapsed * speed-up.

    The speed-up is first measured over ``first_window_s`` of GCS time, then refined
    over windows of ``window_s``; ``measured`` tells whether it has been measured yet.
    """

    def __init__(self, window_s: float = 1.0, first_window_s: float = 0.25) -> None:
        self.window_s = window_s
        self.first_window_s = first_window_s
        self.speedup = 1.0
        self.measured = False
        self._last: tuple[float, float] | None = None  # (gcs s, vehicle s)
        self._anchor: tuple[float, float] | None = None

    def update(self, now_s: float, vehicle_s: float) -> None:
        """A vehicle stamp ``vehicle_s`` seen at GCS time ``now_s``."""
        if self._last is not None and vehicle_s < self._last[1] - 1.0:
            self._anchor = None  # vehicle restarted
        elif self._last is not None and vehicle_s <= self._last[1]:
            return
        self._last = (now_s, vehicle_s)
        if self._anchor is None:
            self._anchor = (now_s, vehicle_s)
            return
        span = now_s - self._anchor[0]
        if span >= (self.window_s if self.measured else self.first_window_s):
            measured = (vehicle_s - self._anchor[1]) / span
            if measured > 0.0:
                self.speedup = 0.5 * (self.speedup + measured) if self.measured else measured
                self.measured = True
            self._anchor = (now_s, vehicle_s)

    def now(self, now_s: float) -> float | None:
        """Estimated vehicle time (s) at GCS time ``now_s`` (None before any stamp)."""
        if self._last is None:
            return None
        return self._last[1] + max(0.0, now_s - self._last[0]) * self.speedup


class GuidedLegRunner:
    """Streams one GuidedLeg and hands the mission back to AUTO (see module doc).

    ``state``: 'entering' (GUIDED asked for), 'streaming', 'resuming', 'done',
    'aborted' or 'failed'.
    """

    def __init__(self, leg: GuidedLeg, target: tuple[int, int],
                 send: Callable[[Message], None], command: CommandFn,
                 log: Callable[[str, str], None], rate_hz: float = 20.0,
                 lead_s: float = 0.0, sysid: int = 255, compid: int = 190) -> None:
        self.leg = leg
        self.target = target
        self.t0_s: float | None = None
        self.period_s = 1.0 / rate_hz
        self.lead_s = lead_s
        self.state = "entering"
        self.sent = 0
        self._send, self._command, self._log = send, command, log
        self._mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._next_s = 0.0
        self._guided_ok = False
        self._begun_rx_s = 0.0
        self._command("mode GUIDED", CMD_DO_SET_MODE, (CUSTOM_MODE_FLAG, MODE_NUMBERS["GUIDED"]),
                      self._on_guided)

    @property
    def active(self) -> bool:
        return self.state in ("entering", "streaming", "resuming")

    @property
    def end_s(self) -> float:
        """Vehicle time at which the curve ends (inf before streaming began)."""
        if self.t0_s is None:
            return float("inf")
        return self.t0_s + self.leg.curve.duration_s

    def target_message(self, t_vehicle_s: float) -> Message:
        """SET_POSITION_TARGET_LOCAL_NED of the curve at vehicle time ``t_vehicle_s``."""
        t0 = t_vehicle_s if self.t0_s is None else self.t0_s
        curve = self.leg.curve
        t = min(max(t_vehicle_s - t0, 0.0), curve.duration_s)
        pos, vel, acc = (a[0] for a in curve.flown(np.array([t])))
        boot_ms = int(max(t_vehicle_s, 0.0) * 1000.0) & 0xFFFFFFFF
        return self._mav.set_position_target_local_ned_encode(
            boot_ms, *self.target, FRAME_LOCAL_NED, 0,
            *(float(v) for v in pos), *(float(v) for v in vel), *(float(v) for v in acc),
            float(curve.yaw_rad), 0.0)

    def _send_target(self, vehicle_now_s: float) -> None:
        self._send(self.target_message(vehicle_now_s + self.lead_s))
        self.sent += 1
        self._next_s = max(self._next_s + self.period_s, vehicle_now_s + 0.5 * self.period_s)

    def step(self, now_s: float, vehicle_now_s: float | None, mode: str,
             mode_rx_s: float | None) -> None:
        """Act at GCS time ``now_s`` / vehicle time ``vehicle_now_s``, given the vehicle's
        ``mode`` from the heartbeat received at GCS time ``mode_rx_s``."""
        if not self.active or vehicle_now_s is None:
            return
        if self.state == "entering":
            if not self._guided_ok:
                return
            self.state, self.t0_s, self._begun_rx_s = "streaming", vehicle_now_s, now_s
            self._next_s = vehicle_now_s
            self._log("info", f"guided leg: item {self.leg.file_index + 1} streamed by the GCS")
        fresh = mode_rx_s is not None and mode_rx_s > self._begun_rx_s
        if self.state == "streaming" and fresh and mode != "GUIDED":
            self.state = "aborted"
            self._log("warning", f"guided leg stopped: the vehicle switched to {mode}")
            return
        if self.state == "streaming" and vehicle_now_s >= self._next_s:
            self._send_target(vehicle_now_s)
        if self.state == "streaming" and vehicle_now_s >= self.end_s:
            self.state = "resuming"
            self._command(f"mission current {self.leg.resume_seq}", CMD_DO_SET_MISSION_CURRENT,
                          (float(self.leg.resume_seq),), self._on_current)

    def _on_guided(self, handle: CommandHandle) -> None:
        if self.state != "entering":
            return
        if handle.accepted:
            self._guided_ok = True
        else:
            self.state = "failed"
            self._log("error", f"guided leg not flown: {handle.message}")

    def _on_current(self, handle: CommandHandle) -> None:
        if self.state != "resuming":
            return
        if not handle.accepted:
            self._send(self._mav.mission_set_current_encode(*self.target, self.leg.resume_seq))
        self._command("mode AUTO", CMD_DO_SET_MODE, (CUSTOM_MODE_FLAG, MODE_NUMBERS["AUTO"]),
                      self._on_auto)

    def _on_auto(self, handle: CommandHandle) -> None:
        if self.state != "resuming":
            return
        if handle.accepted:
            self.state = "done"
            self._log("info", f"guided leg done: AUTO resumes at item {self.leg.resume_seq}")
        else:
            self.state = "failed"
            self._log("error", f"guided leg: could not resume AUTO: {handle.message}")
