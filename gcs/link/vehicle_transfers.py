"""The link's mission transfers: upload, download and clear (one at a time), and the
plan the GCS then knows the vehicle holds.

``MissionTransfers`` is a part of ``gcs.link.vehicle_link.VehicleLink``; what it needs of
the link is ``gcs.link.vehicle_core.VehicleCore``. ``_transfer_replies`` and
``_transfer_timers`` are the link's round. A job's stages and handle are
``gcs.link.transfer_stages``; the protocol itself is ``gcs.protocol.mission_client``
(I/O-free).

A mission goes with its geofence and rally points, as QGroundControl sends them: one
transfer per mission_type, mission (0), then fence (1), then rally (2), all behind one
``PlanTransferHandle``. ``upload_mission`` sends the fence and the rally points to a
vehicle whose AUTOPILOT_VERSION advertises MAV_PROTOCOL_CAPABILITY_MISSION_FENCE /
_RALLY (asked for with MAV_CMD_REQUEST_MESSAGE when not yet heard), empty ones too, so
that a plan without them clears the vehicle's old ones (as QGroundControl does). To a
vehicle without the capability it uploads the mission alone, and says why, in the log
(a warning) and in ``handle.notes``, when the plan had a fence or rally points.
``download`` fetches all three from a vehicle that advertises them (the handle's
``items``, ``fence_items``, ``rally_items``; its ``mission`` carries ``fence`` and
``rally``). Fence and rally items are global (lat/lon, MAV_FRAME_GLOBAL_RELATIVE_ALT):
in the link's default local frame they are placed around the vehicle's home
(HOME_POSITION, asked for if unknown), as the mission is.

A download is turned into a mission relative to the vehicle's home (HOME_POSITION). If
the home is not known yet, the link asks for it (MAV_CMD_GET_HOME_POSITION) when the
download starts and waits up to ``HOME_WAIT_S`` after the items are in; without it the
download fails saying so (no default home is assumed).
"""

from __future__ import annotations

from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.areas import FenceError, Geofence, check_fence, check_rally
from autopilot.mission.fence import fence_to_mav_items, rally_to_mav_items
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission
from autopilot.mission.wire import FENCE, MISSION, RALLY
from gcs.files.mission_plan import UploadPlan, build_plan
from gcs.link.events import PlanEvent, TransferEvent, TransferHandle
from gcs.link.transfer_stages import (
    CAPABILITY,
    CAPABILITY_NAME,
    HOME_WAIT_S,
    NO_HOME,
    WHAT,
    PlanTransferHandle,
    Stage,
    Transfer,
    counts_text,
    downloaded_mission,
    has_fence,
    same_commands,
    same_items,
    stage_label,
)
from gcs.link.vehicle_core import VehicleCore
from gcs.protocol.command_client import CommandHandle
from gcs.protocol.mission_client import MissionDownload, MissionUpload

Message = mavlink2.MAVLink_message


class MissionTransfers(VehicleCore):
    """Mission upload, download and clear of a VehicleLink (see module doc)."""

    # What it needs of the link: gcs.link.vehicle_core.VehicleCore. Its own state (the
    # link initialises the first four):
    _transfer: Transfer | None  # the stage's transfer in progress
    _transfer_handle: TransferHandle | None  # the job's handle
    _transfer_plan: UploadPlan | None  # the plan an upload job sends
    _home_wait: tuple[TransferHandle, float] | None  # a download waiting for the home
    capabilities: int | None = None
    """AUTOPILOT_VERSION.capabilities (MAV_PROTOCOL_CAPABILITY bits), None until heard."""
    _stages: tuple[Stage, ...] = ()  # the job's stages still to run
    _caps_request: CommandHandle | None = None
    _stage_wait_until: float | None = None  # a stage waiting for the home, until then (s)

    # ---- public --------------------------------------------------------------------

    def upload(self, plan: UploadPlan) -> PlanTransferHandle:
        """Upload a plan's items (the mission only); on success it becomes ``self.plan``."""
        return self._begin_job("upload", [Stage(MISSION, False, plan.items)], plan)

    def upload_mission(self, mission: Mission) -> PlanTransferHandle:
        """Build the plan of ``mission`` (frame ``self.frame``) and upload it, then its
        fence and rally points if it has them and the vehicle takes them (module doc).
        ValueError (nothing sent) for a fence or rally point the vehicle would refuse."""
        try:  # a fence the vehicle would refuse stops the upload before anything goes
            if mission.fence is not None:
                check_fence(mission.fence)
            check_rally(mission.rally)
        except FenceError as exc:
            raise ValueError(f"{mission.name}: {exc}") from None
        plan = build_plan(mission, self.frame)
        origin = None if self.frame == "local" else (mission.home or Home())
        # As QGroundControl: the fence and rally points always follow the mission, empty
        # ones too, so that a plan without them clears what the vehicle held before.
        stages = [Stage(MISSION, False, plan.items),
                  Stage(FENCE, False, fence=mission.fence if has_fence(mission) else None,
                         origin=origin),
                  Stage(RALLY, False, rally=tuple(mission.rally), origin=origin)]
        return self._begin_job("upload", stages, plan)

    def download(self) -> PlanTransferHandle:
        """Download the vehicle's mission, fence and rally points; ``handle.items`` and
        ``handle.mission`` on success (an error if the vehicle's home stays unknown, see
        module doc)."""
        stages = [Stage(t, True) for t in (MISSION, FENCE, RALLY)]
        handle = self._begin_job("download", stages)
        if not handle.done and self.state.home is None:
            self.request_home()
        return handle

    def clear_mission(self) -> PlanTransferHandle:
        """Clear the vehicle's mission (an upload of no items)."""
        return self._begin_job("clear", [Stage(MISSION, False)])

    # ---- the round -----------------------------------------------------------------

    def _transfer_replies(self, msg: Message, now: float) -> None:
        if msg.get_type() == "AUTOPILOT_VERSION":
            self.capabilities = int(msg.capabilities)
        if self._transfer is not None:
            for reply in self._transfer.handle(msg, now):
                self._send(reply)
            self._transfer_progress(now)
        elif self._stages:
            self._advance(now)
        if self._home_wait is not None and self.state.home is not None:
            self._finish_download(self._home_wait[0])

    def _transfer_timers(self, now: float) -> None:
        if self._transfer is not None:
            for m in self._transfer.poll(now):
                self._send(m)
            self._transfer_progress(now)
        elif self._stages:
            self._advance(now)
        if self._home_wait is not None and now >= self._home_wait[1]:
            self._finish_download(self._home_wait[0])

    # ---- internals -----------------------------------------------------------------

    def _busy(self) -> bool:
        h = self._transfer_handle
        return (self._transfer is not None or self._home_wait is not None
                or bool(self._stages) or (h is not None and not h.done))

    def _begin_job(self, kind: str, stages: list[Stage],
                   plan: UploadPlan | None = None) -> PlanTransferHandle:
        with self._lock:
            handle = PlanTransferHandle(kind)
            if self._busy():
                handle.finish("another mission transfer is in progress")
            elif self.state.sysid is None:
                handle.finish("no vehicle connected")
            if handle.done:
                self._log("error", f"mission {kind}: {handle.error}")
                self._emit(TransferEvent(kind, 0, 0, True, handle.error))
                return handle
            now = self._clock()
            self._transfer_handle, self._transfer_plan = handle, plan
            self._stages, self._stage_wait_until = tuple(stages), None
            extra = [s for s in stages if s.mission_type != MISSION]
            if extra and self.capabilities is None:
                self._ask_capabilities()
            if any(not s.download and s.origin is None for s in extra) \
                    and self.state.home is None:
                self.request_home()
            self._advance(now)
            return handle

    def _ask_capabilities(self) -> None:
        """MAV_CMD_REQUEST_MESSAGE(AUTOPILOT_VERSION): the vehicle's capability bits."""
        self._caps_request = self._command(
            "request AUTOPILOT_VERSION", mavlink2.MAV_CMD_REQUEST_MESSAGE,
            (float(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION),))

    def _advance(self, now: float) -> None:
        """Start the job's next stage, skip the ones the vehicle cannot take, or wait (for
        its AUTOPILOT_VERSION or its home); with none left, end the job."""
        handle = self._transfer_handle
        assert handle is not None
        while self._stages:
            stage = self._stages[0]
            if stage.mission_type != MISSION:
                skip = self._capability_problem(stage, handle.kind)
                if skip is None:
                    return  # waiting for AUTOPILOT_VERSION
                if skip and stage.clears:  # nothing to send to a vehicle without them
                    self._stages = self._stages[1:]
                    continue
                if skip:
                    self._stages = self._stages[1:]
                    handle.notes.append(skip)
                    self._log("info" if stage.download else "warning",
                              f"mission {handle.kind}: {skip}")
                    continue
            items = self._stage_items(stage, now)
            if items is None:
                return  # waiting for the vehicle's home
            if isinstance(items, str):
                self._stages = ()
                self._finish_transfer(handle, items)
                return
            self._stages = self._stages[1:]
            self._start_stage(stage, items, now)
            return
        if handle.kind == "download":
            self._home_wait = (handle, now + HOME_WAIT_S)
            if self.state.home is not None:
                self._finish_download(handle)
        else:
            self._finish_transfer(handle, None)

    def _capability_problem(self, stage: Stage, kind: str) -> str | None:
        """'' if the vehicle takes ``stage``'s type, why not if it does not, None while its
        AUTOPILOT_VERSION may still come."""
        caps = self.capabilities
        what = WHAT[stage.mission_type]
        if caps is None:
            if self._caps_request is None:
                self._ask_capabilities()
            if self._caps_request is not None and not self._caps_request.done:
                return None
            return (f"the vehicle sent no AUTOPILOT_VERSION, so it may not support "
                    f"{'fences' if stage.mission_type == FENCE else 'rally points'}: "
                    f"{what} not {kind}ed")
        if caps & CAPABILITY[stage.mission_type]:
            return ""
        done = "uploaded the mission only" if kind == "upload" else f"{what} not downloaded"
        return (f"the vehicle does not support "
                f"{'fences' if stage.mission_type == FENCE else 'rally points'} (no "
                f"{CAPABILITY_NAME[stage.mission_type]} in its AUTOPILOT_VERSION): {done}")

    def _stage_items(self, stage: Stage, now: float) -> list[MavItem] | str | None:
        """The items ``stage`` uploads ([] for a download); None while waiting for the
        vehicle's home; an error string if it never came."""
        if stage.download or stage.mission_type == MISSION or stage.clears:
            return list(stage.items)
        origin = stage.origin
        if origin is None:
            if self.state.home is None:
                if self._stage_wait_until is None:
                    self._stage_wait_until = now + HOME_WAIT_S
                if now < self._stage_wait_until:
                    return None
                return (f"{WHAT[stage.mission_type]} upload: the vehicle's home position is "
                        "unknown (no HOME_POSITION received, MAV_CMD_GET_HOME_POSITION "
                        "unanswered): cannot place it")
            origin = Home(*self.state.home)
        self._stage_wait_until = None
        try:
            if stage.mission_type == FENCE:
                return fence_to_mav_items(stage.fence or Geofence(), origin)
            return rally_to_mav_items(stage.rally, origin)
        except ValueError as exc:  # e.g. a point too far from home for a latitude
            return f"{WHAT[stage.mission_type]} upload: cannot place it: {exc}"

    def _start_stage(self, stage: Stage, items: list[MavItem], now: float) -> None:
        sysid, compid = self._target()
        own = dict(sysid=self.sysid, compid=self.compid, mission_type=stage.mission_type)
        if stage.download:
            self._transfer = MissionDownload(sysid, compid, now, **own)
        else:
            self._transfer = MissionUpload(items, sysid, compid, now, **own)
        for m in self._transfer.start(now):
            self._send(m)
        self._transfer_progress(now)

    def _transfer_progress(self, now: float) -> None:
        t, handle = self._transfer, self._transfer_handle
        if t is None or handle is None:
            return
        if t.mission_type == MISSION:
            handle.progress = t.progress
        if not t.done:
            self._emit(TransferEvent(stage_label(handle.kind, t.mission_type), *t.progress))
            return
        self._transfer = None
        if t.error is not None:
            self._stages = ()
            error = t.error if t.mission_type == MISSION else (
                f"{stage_label(handle.kind, t.mission_type)}: {t.error}"
                + (" (the mission itself was uploaded)" if handle.kind == "upload" else ""))
            self._finish_transfer(handle, error)
            return
        self._stage_done(handle, t)
        self._advance(now)

    def _stage_done(self, handle: TransferHandle, t: Transfer) -> None:
        """Keep what one stage brought; an uploaded mission is the vehicle's at once."""
        name = WHAT[t.mission_type].split()[0]
        if isinstance(handle, PlanTransferHandle):
            handle.counts[name] = t.progress[1]
        if isinstance(t, MissionDownload):
            if t.mission_type == MISSION:
                handle.items = t.items
            elif isinstance(handle, PlanTransferHandle):
                setattr(handle, f"{name}_items", t.items)
        elif t.mission_type == MISSION:
            self._adopt_plan(self._transfer_plan if handle.kind == "upload" else None)

    def _finish_transfer(self, handle: TransferHandle, error: str | None) -> None:
        done, total = handle.progress
        handle.finish(error)
        self._emit(TransferEvent(handle.kind, done, total, True, error))
        if error is None:
            self._log("info", f"mission {handle.kind}: done ({counts_text(handle, total)})")
        else:
            self._log("error", f"mission {handle.kind}: {error}")

    def _finish_download(self, handle: TransferHandle) -> None:
        self._home_wait = None
        home = self.state.home
        self._finish_transfer(handle, NO_HOME if home is None else
                              self._adopt_download(handle, Home(*home)))

    def _adopt_plan(self, plan: UploadPlan | None) -> None:
        if self.runner is not None and self.runner.active:
            self.runner.state = "aborted"
            self._log("warning", "guided leg stopped: the mission changed")
        self.plan = plan
        self._legs_done.clear()
        self.state.forget_mission_progress()
        self._emit(PlanEvent(plan, plan.mission if plan is not None else None))

    def _adopt_download(self, handle: TransferHandle, home: Home) -> str | None:
        mission = downloaded_mission(handle, home)
        if isinstance(mission, str):
            return mission
        handle.mission = mission
        if self.plan is not None and same_items(self.plan.items, handle.items):
            if self.plan.mission.fence != mission.fence or \
                    self.plan.mission.rally != mission.rally:
                self.plan = replace(self.plan, mission=replace(
                    self.plan.mission, fence=mission.fence, rally=mission.rally))
            self._emit(PlanEvent(self.plan, self.plan.mission))
            return None
        rebuilt = build_plan(mission, self.frame, home) if mission.items else None
        if rebuilt is not None and not same_commands(rebuilt.items, handle.items):
            rebuilt = UploadPlan(mission, tuple(handle.items), (None,) * len(handle.items), ())
        self._adopt_plan(rebuilt)
        return None
