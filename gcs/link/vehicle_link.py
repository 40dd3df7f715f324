"""The ground station's link to one vehicle: ``VehicleLink``, a
``gcs.link.interface.GroundLink`` for the app and the headless commands. This module is
its thread and transport; its commands (arm, modes, takeoff, parameters, the
controller) are ``gcs.link.vehicle_commands`` and its mission transfers (upload,
download, clear) ``gcs.link.vehicle_transfers``, parts that declare what they need of
it in ``gcs.link.vehicle_core``. A new COMMAND_LONG goes in ``vehicle_commands``; a new
message the GCS tracks goes in ``gcs.protocol.vehicle_state``.

It owns the transport (``autopilot.link.transport.UdpLinks``, default
``udpin:127.0.0.1:14550``: it listens and learns the vehicle as its peer; with
``signing_key``, 32 bytes, everything it sends is MAVLink 2 signed, badly signed or
replayed messages are dropped, counted in ``link_stats.bad_signatures``, and unsigned
ones are ignored but for RADIO_STATUS, counted in ``unsigned_dropped``), sends its own
HEARTBEAT (MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID) at 1 Hz of wall time, as every ground
station does (the vehicle counts its link timeouts in wall seconds), tracks the vehicle
(``gcs.protocol.vehicle_state``), streams guided legs (``gcs.protocol.guided_leg``: the
Lissajous items, see ``gcs.files.mission_plan``) and records every packet both ways in a
``.tlog``.

Several vehicles on one port: ``gcs.link.fleet_link.FleetLink`` runs one VehicleLink per
vehicle over a shared transport (each gets a routed view of it, and ``tlog_writer``, the
fleet's one .tlog); a lone VehicleLink tracks the first vehicle it hears.

Driving: ``step(now_s)`` does one round (receive, handle, timers) on the GCS's monotonic
clock; ``start()`` runs it on a daemon thread, ``stop()`` ends it. Tests call ``step``
with fake time and a fake transport (a ``gcs.link.interface.Transport``:
``receive()``, ``send(peer, msg)``, ``broadcast(msg)``, ``peers`` and ``close()``).
Every public method is thread-safe. Listeners (``subscribe``) get ``gcs.link.events``
objects on the link's thread, after the round that made them, outside the link's lock.
A listener that raises does not stop the link: the first exception of each listener is
logged (``logging``, logger ``gcs.link``) with its traceback, and all are counted in
``listener_errors``.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.link.transport import UdpLinks
from gcs.files.mission_plan import UploadPlan
from gcs.files.tlog import TlogWriter
from gcs.link.events import LinkEvent, LogEvent, SnapshotEvent, TransferHandle
from gcs.link.interface import GroundLink, Transport
from gcs.link.stepped import SteppedLink
from gcs.link.transfer_stages import Transfer
from gcs.link.vehicle_commands import Refusal, VehicleCommands
from gcs.link.vehicle_transfers import MissionTransfers
from gcs.protocol.command_client import RETRY_TIMEOUT_S, Commands
from gcs.protocol.controller_select import ControllerSelect, announced_controller
from gcs.protocol.guided_leg import ClockEstimate, GuidedLegRunner
from gcs.protocol.param_client import ParamClient, ParamEntry
from gcs.protocol.statustext import StatusTextAssembler
from gcs.protocol.vehicle_state import Snapshot, VehicleState

Message = mavlink2.MAVLink_message
DEFAULT_URL = "udpin:127.0.0.1:14550"
SEVERITY_LEVEL = {0: "error", 1: "error", 2: "error", 3: "error", 4: "warning"}
logger = logging.getLogger("gcs.link")


class VehicleLink(SteppedLink, VehicleCommands, MissionTransfers, GroundLink):
    """GCS side of every protocol (see module doc). Times in s, ``now_s`` monotonic."""

    def __init__(
        self,
        url: str = DEFAULT_URL,
        *,
        transport: Transport | None = None,
        tlog_path: str | Path | None = None,
        sysid: int = 255,
        compid: int = 190,
        heartbeat_timeout_s: float = 2.0,
        snapshot_hz: float = 25.0,
        stream_rate_hz: float = 20.0,
        stream_lead_s: float = 0.0,
        command_timeout_s: float = RETRY_TIMEOUT_S,
        frame: str = "local",
        clock: Callable[[], float] = time.monotonic,
        wall_clock: Callable[[], float] = time.time,
        idle_s: float = 0.002,
        signing_key: bytes | None = None,
        tlog_writer: TlogWriter | None = None,
    ) -> None:
        self.url = url
        self.sysid, self.compid = sysid, compid
        self.frame = frame
        self.stream_rate_hz = stream_rate_hz
        self.stream_lead_s = stream_lead_s
        self._clock, self._wall = clock, wall_clock
        self._idle_s = idle_s
        self._snapshot_period_s = 1.0 / snapshot_hz
        self.signing = signing_key is not None
        self.unsigned_dropped = 0  # messages ignored for want of a signature (keyed link)
        self._transport = transport if transport is not None else UdpLinks(
            [url], sysid=sysid, compid=compid, signing_key=signing_key)
        self._tlog = tlog_writer if tlog_writer is not None else (
            TlogWriter(tlog_path) if tlog_path is not None else None)
        self._mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.state = VehicleState(heartbeat_timeout_s=heartbeat_timeout_s)
        self.commands = Commands(sysid, compid, timeout_s=command_timeout_s)
        self.params = ParamClient(sysid, compid)
        self.clock_estimate = ClockEstimate()
        self._statustext = StatusTextAssembler()
        self.plan: UploadPlan | None = None
        self.runner: GuidedLegRunner | None = None
        self._legs_done: set[int] = set()
        self._transfer: Transfer | None = None
        self._transfer_handle: TransferHandle | None = None
        self._transfer_plan: UploadPlan | None = None
        self._home_wait: tuple[TransferHandle, float] | None = None
        self._controller_select: ControllerSelect | None = None
        self._peer: Any = None
        self._was_connected = False
        self._last_heartbeat_s: float | None = None
        self._next_heartbeat_s = 0.0
        self._next_snapshot_s = -1.0
        self._snapshot = Snapshot()
        self._events: list[LinkEvent] = []
        self._listeners: list[Callable[[LinkEvent], None]] = []
        self._broken_listeners: set[int] = set()  # id()s of listeners that raised
        self.listener_errors = 0  # exceptions raised by listeners
        self._log_history: deque[LogEvent] = deque(maxlen=50)
        self._texts: deque[tuple[int, float, int, str]] = deque(maxlen=20)  # (n, now, sev, text)
        self._texts_heard = 0  # the vehicle's STATUSTEXTs so far (numbers them)
        self._refusals: list[Refusal] = []
        self._lock = threading.RLock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._closed = False
        self.steps = 0

    # ---- lifetime ------------------------------------------------------------------

    @property
    def tlog_path(self) -> Path | None:
        return self._tlog.path if self._tlog is not None else None

    @property
    def link_stats(self) -> Any:
        """The transport's traffic counters (``LinkStats``), None for a fake transport."""
        return getattr(self._transport, "stats", None)

    def stop(self) -> None:
        """Stop the thread (if any), close the transport and the tlog."""
        self._stop_thread()
        with self._lock:
            if not self._closed:
                self._closed = True
                self._transport.close()
                if self._tlog is not None:
                    self._tlog.close()

    close = stop

    def subscribe(self, listener: Callable[[LinkEvent], None]) -> Callable[[], None]:
        """Call ``listener(event)`` for every event; returns an unsubscribe function.

        The recent log lines and the latest snapshot are replayed to it at once.
        """
        with self._lock:
            self._listeners.append(listener)
            replay: list[LinkEvent] = [*self._log_history, SnapshotEvent(self._snapshot)]
        for event in replay:
            self._deliver(listener, event)
        return self._unsubscriber(listener)

    # ---- the round -----------------------------------------------------------------

    def step(self, now_s: float | None = None) -> None:
        """Receive and handle everything pending, then run the timers."""
        with self._lock:
            if self._closed:
                return
            now = self._clock() if now_s is None else now_s
            self.steps += 1
            trusted = getattr(self._transport, "trusted", None)
            for peer, msg in self._transport.receive():
                if self.signing and trusted is not None and not trusted(msg) \
                        and msg.get_type() != "RADIO_STATUS":
                    self._drop_unsigned(msg)
                    continue
                self._on_message(peer, msg, now)
            self._timers(now)
        self._deliver_pending()

    def _emit(self, event: LinkEvent) -> None:
        self._events.append(event)
        if isinstance(event, LogEvent):
            self._log_history.append(event)

    def _log(self, level: str, text: str) -> None:
        self._emit(LogEvent(level, text, self._wall()))

    def _record(self, msg: Message) -> None:
        if self._tlog is not None:
            self._tlog.write_message(msg, self._wall())

    def _send(self, msg: Message) -> bool:
        """Send to the vehicle (or every peer before it is known); True if it went out."""
        if self._closed:
            return False
        peers = self._transport.peers
        if self._peer is not None and self._peer in peers:
            sent = self._transport.send(self._peer, msg)
        else:
            sent = self._transport.broadcast(msg) > 0
        if sent:
            self._record(msg)
        return sent

    def _target(self) -> tuple[int, int]:
        return (self.state.sysid or 1, self.state.compid or 1)

    def _drop_unsigned(self, msg: Message) -> None:
        """A keyed link ignores unsigned messages (MAVLink's advice: only RADIO_STATUS may
        pass), so a spoofed vehicle cannot feed it telemetry; they are still logged."""
        self._record(msg)
        self.unsigned_dropped += 1
        if self.unsigned_dropped == 1:
            self._log("warning", "signing on: ignoring unsigned messages (is the vehicle "
                                 "started with the same --signing-key-file?)")

    def _on_message(self, peer: Any, msg: Message, now: float) -> None:
        self._record(msg)
        if (msg.get_srcSystem(), msg.get_srcComponent()) == (self.sysid, self.compid):
            return
        before = self.state.vehicle_time_s
        self.state.handle(msg, now)
        if not self.state.is_vehicle(msg):
            return
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self._peer = peer
        after = self.state.vehicle_time_s
        if after is not None and after != before:
            self.clock_estimate.update(now, after)
            if before is not None and after < before - 2.0:
                self._log("warning", "the vehicle restarted: its mission is unknown, upload "
                                     "it again")
                if self.plan is not None:
                    self._adopt_plan(None)
        self._command_replies(msg, now)
        self._transfer_replies(msg, now)
        if kind == "STATUSTEXT":
            done = self._statustext.feed(msg, now)
            if done is not None:
                self._vehicle_text(done, now)
        elif kind == "MISSION_ITEM_REACHED":
            index = self.plan.file_index(msg.seq) if self.plan is not None else None
            label = f" (file item {index + 1})" if index is not None else ""
            self._log("info", f"mission item {msg.seq} reached{label}")

    def _vehicle_text(self, done: tuple[int, str], now: float) -> None:
        severity, text = done
        self._texts.append((self._texts_heard, now, severity, text))
        self._texts_heard += 1
        label = announced_controller(text)
        if label is not None:
            self._controller_announced(label)
        self._log(SEVERITY_LEVEL.get(severity, "info"), f"vehicle: {text}")

    def recent_texts(self, within_s: float = 1.0) -> list[str]:
        """The vehicle's STATUSTEXTs of the last ``within_s`` seconds (GCS clock)."""
        with self._lock:
            now = self._clock()
            return [text for _n, t, _severity, text in self._texts if now - t <= within_s]

    def _warning_since(self, first: int) -> str | None:
        """The first warning (or worse) among the vehicle's texts numbered ``first`` on
        (``_texts_heard`` when a command went out): why it refused that command, if said."""
        return next((text for n, _t, severity, text in self._texts
                     if n >= first and severity <= mavlink2.MAV_SEVERITY_WARNING), None)

    def _timers(self, now: float) -> None:
        period = 1.0  # s of GCS (wall) time, like QGroundControl and MAVProxy
        if now >= self._next_heartbeat_s - 1e-9:
            sent = self._send(self._mav.heartbeat_encode(
                mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                mavlink2.MAV_STATE_ACTIVE))
            if sent:  # with nobody to send to yet, try again next round
                self._last_heartbeat_s = now
                self._next_heartbeat_s = max(self._next_heartbeat_s + period, now + 0.5 * period)
        connected = self.state.connected(now)
        if connected != self._was_connected:
            self._was_connected = connected
            if connected:
                self._log("info", f"link up: vehicle {self.state.sysid}/{self.state.compid}")
                for m in self.params.read("CTRL_TYPE", self._target()):
                    self._send(m)
                self._send(self._mav.command_long_encode(  # the vehicle's "Controller: X"
                    *self._target(), mavlink2.MAV_CMD_DO_SEND_BANNER, 0, 0, 0, 0, 0, 0, 0, 0))
            else:
                timeout = self.state.heartbeat_timeout_s
                self._log("error", f"link lost: no heartbeat for {timeout:g} s")
        self._command_timers(now)
        self._transfer_timers(now)
        self._guided(now)
        for done in self._statustext.flush(now):
            self._vehicle_text(done, now)
        if now >= self._next_snapshot_s:
            self._next_snapshot_s = now + self._snapshot_period_s
            self._snapshot = self._make_snapshot(now)
            self._emit(SnapshotEvent(self._snapshot))

    def _guided(self, now: float) -> None:
        mode = self.state.mode
        runner = self.runner
        if runner is not None and runner.active:
            runner.step(now, self.clock_estimate.now(now), mode, self.state.last_heartbeat_s)
            return
        plan = self.plan
        if plan is None or not self.state.armed or mode != "AUTO":
            return
        leg = plan.leg_at(self.state.mission_seq)
        vehicle_now = self.clock_estimate.now(now)
        if leg is None or leg.hold_seq in self._legs_done or vehicle_now is None:
            return
        self._legs_done.add(leg.hold_seq)
        self.runner = GuidedLegRunner(
            leg, self._target(), self._send, self._command, self._log,
            rate_hz=self.stream_rate_hz, lead_s=self.stream_lead_s, sysid=self.sysid,
            compid=self.compid)

    # ---- queries -------------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        """The latest Snapshot (refreshed ``snapshot_hz`` times a second by ``step``)."""
        with self._lock:
            return self._snapshot

    def param_table(self) -> dict[str, ParamEntry]:
        """A copy of the parameters known so far, by name."""
        with self._lock:
            return dict(self.params.params)

    def fresh_snapshot(self) -> Snapshot:
        """A Snapshot computed now."""
        with self._lock:
            return self._make_snapshot(self._clock())

    def _make_snapshot(self, now: float) -> Snapshot:
        return self.state.snapshot(
            now, streaming=self.runner is not None and self.runner.active,
            tlog_path=str(self.tlog_path) if self.tlog_path else None)

    def wait_connected(self, timeout_s: float) -> bool:
        return self.wait_until(lambda: self.state.connected(self._clock()), timeout_s)

