"""The link's commands: COMMAND_LONGs (arm, modes, takeoff, mission start, land, RTL),
parameters (fetch, set) and the controller (CTRL_TYPE). A new command goes here.

Starting a mission from the ground (``arm_and_start_mission``) is three commands, each
sent once the one before is accepted, as QGroundControl does for ArduCopter: GUIDED (a
mode it can be armed in; skipped when already in it), arm, MISSION_START (AUTO: the
takeoff item lifts it off). A refusal stops the sequence and is logged once with the
vehicle's reason (its STATUSTEXT, which may trail the COMMAND_ACK). ``fly_mission``
(AUTO, then arm) runs its two steps the same way.

``VehicleCommands`` is a part of ``gcs.link.vehicle_link.VehicleLink``; what it needs of
the link is ``gcs.link.vehicle_core.VehicleCore``. Every public method is thread-safe
and returns a handle that ends on the vehicle's answer. ``_command_replies`` and
``_command_timers`` are the link's round: answers in, retries out.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.files.mission_plan import UploadPlan
from gcs.link.events import ParamEvent
from gcs.link.vehicle_core import VehicleCore
from gcs.protocol.command_client import CommandHandle, result_name
from gcs.protocol.controller_select import CTRL_TYPE, ControllerHandle, ControllerSelect
from gcs.protocol.guided_leg import CMD_DO_SET_MODE, CUSTOM_MODE_FLAG
from gcs.protocol.param_client import ParamSetHandle
from gcs.protocol.vehicle_state import Snapshot, mode_number

Message = mavlink2.MAVLink_message
FORCE_DISARM = 21196.0
CMD_GET_HOME_POSITION = mavlink2.MAV_CMD_GET_HOME_POSITION
CMD_ARM = mavlink2.MAV_CMD_COMPONENT_ARM_DISARM
CMD_MISSION_START = mavlink2.MAV_CMD_MISSION_START
NO_MISSION = mavlink2.MISSION_STATE_NO_MISSION
NO_PLAN_TOTAL = 65535
"""MISSION_CURRENT.total of a vehicle without a mission (UINT16_MAX)."""
REASON_WAIT_S = 0.5
"""How long (GCS s) a refused step waits for the vehicle's STATUSTEXT saying why."""
Step = tuple[str, int, tuple[float, ...]]
"""(label, command, params) of one step of a command sequence."""


def vehicle_holds_mission(snap: Snapshot) -> bool | None:
    """Whether the vehicle's MISSION_CURRENT says it holds a mission (None: it has not
    said, or it sends no mission state and a zero total, as older vehicles do)."""
    state, total = snap.mission_state, snap.mission_total
    if state == NO_MISSION or total == NO_PLAN_TOTAL:
        return False
    if state in (None, mavlink2.MISSION_STATE_UNKNOWN):
        return True if total else None
    return bool(total)


def mission_start_problem(snap: Snapshot, plan: UploadPlan | None) -> str:
    """Why a disarmed vehicle cannot be armed and started on its mission now ('' if it
    can). A mission this GCS uploaded or downloaded (``plan``) counts: its transfer's
    acknowledgement is newer than a MISSION_CURRENT that may still say "no mission" just
    after an upload (MISSION_START would be refused, and said so, if the vehicle had
    really lost it). Without one, the vehicle's MISSION_CURRENT must say it holds one."""
    if not snap.connected:
        why = "link lost" if snap.ever_connected else "no heartbeat yet"
        return f"not connected to a vehicle ({why})"
    if plan is None and not vehicle_holds_mission(snap):
        return "no mission on the vehicle (select a mission file and upload it with u)"
    return ""


@dataclass
class Refusal:
    """A refused step of a sequence, waiting up to ``until_s`` for the vehicle's reason."""

    done: CommandHandle
    step: CommandHandle
    texts_before: int
    until_s: float


class VehicleCommands(VehicleCore):
    """Commands, parameters and controller selection of a VehicleLink (see module doc)."""

    # What it needs of the link: gcs.link.vehicle_core.VehicleCore. Its own state (the
    # link initialises it):
    _controller_select: ControllerSelect | None  # a controller selection in progress
    _refusals: list[Refusal]  # refused steps waiting for the vehicle's reason

    # ---- the round -----------------------------------------------------------------

    def _command_replies(self, msg: Message, now: float) -> None:
        """COMMAND_ACKs and PARAM_VALUEs from the vehicle."""
        for handle in self.commands.handle(msg, now):
            self._log("info" if handle.accepted else "error", handle.message)
        entries, sets = self.params.handle(msg, now)
        echoed = {h.name for h in sets}
        for entry in entries:
            self._emit(ParamEvent(entry, self.params.count, echo=entry.name in echoed))
        for h in sets:
            self._log("info" if h.accepted else "error", h.message)

    def _command_timers(self, now: float) -> None:
        """Retries and timeouts of commands, parameter sets and a controller selection."""
        resend, failed = self.commands.poll(now)
        for m in resend:
            self._send(m)
        for h in failed:
            self._log("error", h.message)
        out, failed_sets = self.params.poll(now)
        for m in out:
            self._send(m)
        for s in failed_sets:
            kept = self.params.params.get(s.name) if s.echo is not None else None
            if kept is not None:  # refused, its last answer lost: the value kept, as an echo
                self._emit(ParamEvent(kept, self.params.count, echo=True))
            self._log("error", s.message)
        select = self._controller_select
        if select is not None:
            select.poll(now)
            self._controller_settled()
        self._explain_refusals(now)

    # ---- commands ------------------------------------------------------------------

    def _command(self, label: str, command: int, params: tuple[float, ...],
                 on_done: Callable[[CommandHandle], None] | None = None) -> CommandHandle:
        with self._lock:
            handle, msgs = self.commands.send(label, command, params, self._target(),
                                              self._clock(), on_done)
            for m in msgs:
                self._send(m)
            return handle

    def command(self, label: str, command: int, *params: float,
                on_done: Callable[[CommandHandle], None] | None = None) -> CommandHandle:
        """Send COMMAND_LONG ``command`` with ``params`` (param1..7), tracking its ACK."""
        return self._command(label, command, tuple(params), on_done)

    def arm(self) -> CommandHandle:
        return self.command("arm", mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)

    def disarm(self, force: bool = False) -> CommandHandle:
        return self.command("disarm", mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0.0,
                            FORCE_DISARM if force else 0.0)

    def set_mode(self, name: str) -> CommandHandle:
        """DO_SET_MODE with an ArduCopter mode name; ValueError for unknown names."""
        number = mode_number(name)
        return self.command(f"mode {name.upper()}", CMD_DO_SET_MODE, CUSTOM_MODE_FLAG,
                            float(number))

    def hold(self) -> CommandHandle:
        """LOITER: hold position."""
        return self.set_mode("LOITER")

    def takeoff(self, alt_m: float = 3.0) -> CommandHandle:
        """GUIDED (as ArduCopter needs), then NAV_TAKEOFF to ``alt_m`` above home."""
        if self.state.mode == "GUIDED":
            return self.command("takeoff", mavlink2.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0,
                                alt_m)
        done = CommandHandle("takeoff", mavlink2.MAV_CMD_NAV_TAKEOFF, (alt_m,))
        return self._in_mode_then("GUIDED", done, "takeoff", mavlink2.MAV_CMD_NAV_TAKEOFF,
                                  0, 0, 0, float("nan"), 0, 0, alt_m)

    def _in_mode_then(self, mode: str, done: CommandHandle, label: str, command: int,
                      *params: float) -> CommandHandle:
        """DO_SET_MODE ``mode``, then, once it is accepted, ``command`` (logged as
        ``label``); ``done`` finishes with that command's result, or with the mode
        change's refusal (logged)."""

        def after_mode(h: CommandHandle) -> None:
            if not h.accepted:
                done.finish(h.result, h.error)
                self._log("error", f"{done.label}: {h.message}")
                return
            self.command(label, command, *params,
                         on_done=lambda t: done.finish(t.result, t.error))

        self.command(f"mode {mode}", CMD_DO_SET_MODE, CUSTOM_MODE_FLAG,
                     float(mode_number(mode)), on_done=after_mode)
        return done

    def start_mission(self) -> CommandHandle:
        """MISSION_START from the first item (the vehicle switches to AUTO)."""
        with self._lock:
            self._legs_done.clear()
            self.state.forget_mission_progress()
            return self.command("start mission", mavlink2.MAV_CMD_MISSION_START, 0.0, 0.0)

    def fly_mission(self) -> CommandHandle:
        """AUTO, then arm: the vehicle starts the uploaded mission as it arms.

        One step from disarmed to flying (as arming in AUTO on ArduCopter with
        AUTO_OPTIONS, or in Mission mode on PX4), so no MISSION_START can be lost while
        the vehicle's auto-disarm timer runs: at 100x its 10 s are 0.1 s of wall time.
        The steps and a refusal are ``arm_and_start_mission``'s: the handle's ``message``
        says which step and the vehicle's reason ('fly mission: not started: mode AUTO
        refused (DENIED): Mode change to AUTO refused: no mission').
        """
        with self._lock:
            self._legs_done.clear()
            self.state.forget_mission_progress()
            done = CommandHandle("fly mission", CMD_ARM, (1.0,))
            self._run_steps(done, [
                ("mode AUTO", CMD_DO_SET_MODE, (CUSTOM_MODE_FLAG, float(mode_number("AUTO")))),
                ("arm", CMD_ARM, (1.0,))])
            return done

    def arm_and_start_mission(self) -> CommandHandle:
        """From the ground: GUIDED (unless in it), arm, MISSION_START, each once the one
        before is accepted (see module doc). ValueError, with nothing sent, if the
        vehicle is not connected or holds no mission (``mission_start_problem``). The
        handle ends with MISSION_START's result, or with the first refusal: its
        ``message`` says which step and why ('start mission: not started: arm refused
        (DENIED): PreArm: ...')."""
        with self._lock:
            why = mission_start_problem(self._make_snapshot(self._clock()), self.plan)
            if why:
                raise ValueError(why)
            done = CommandHandle("start mission", CMD_MISSION_START, (0.0, 0.0))
            steps: list[Step] = []
            if self.state.mode != "GUIDED":
                steps.append(("mode GUIDED", CMD_DO_SET_MODE,
                              (CUSTOM_MODE_FLAG, float(mode_number("GUIDED")))))
            steps += [("arm", CMD_ARM, (1.0,)), ("start mission", CMD_MISSION_START, (0.0, 0.0))]
            self._run_steps(done, steps)
            return done

    def _run_steps(self, done: CommandHandle, steps: list[Step]) -> None:
        """Send ``steps[0]``; once it is accepted, the rest. ``done`` ends with the last
        step's result, or with the first refusal (``_refused``)."""
        label, command, params = steps[0]
        texts_before = self._texts_heard
        if command == CMD_MISSION_START:
            self._legs_done.clear()
            self.state.forget_mission_progress()

        def after(h: CommandHandle) -> None:
            if not h.accepted:
                self._refused(done, h, texts_before)
            elif len(steps) > 1:
                self._run_steps(done, steps[1:])
            else:
                done.finish(h.result)

        self._command(label, command, params, after)

    def _refused(self, done: CommandHandle, step: CommandHandle, texts_before: int) -> None:
        """A step was refused or went unanswered: end ``done`` once the vehicle's reason
        is heard (a warning text after ``texts_before``), or ``REASON_WAIT_S`` later; at
        once for an unanswered step."""
        wait_s = REASON_WAIT_S if step.result is not None else 0.0
        self._refusals.append(Refusal(done, step, texts_before, self._clock() + wait_s))
        self._explain_refusals(self._clock())

    def _explain_refusals(self, now: float) -> None:
        for r in list(self._refusals):
            reason = self._warning_since(r.texts_before) if r.step.result is not None else None
            if reason is None and now < r.until_s:
                continue
            self._refusals.remove(r)
            step = r.step
            if step.result is not None:
                text = f"not started: {step.label} refused ({result_name(step.result)})"
            else:
                text = f"not started: {step.label}: {step.error}"
            if reason:
                text += f": {reason}"
            if step.command == CMD_MISSION_START:
                text += " (the vehicle is armed: d disarms it)"
            r.done.finish(step.result, text)
            self._log("error", r.done.message)

    def land(self) -> CommandHandle:
        return self.command("land", mavlink2.MAV_CMD_NAV_LAND, 0, 0, 0, float("nan"))

    def rtl(self) -> CommandHandle:
        return self.command("RTL", mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    def request_home(self) -> CommandHandle:
        """MAV_CMD_GET_HOME_POSITION: the vehicle answers with HOME_POSITION."""
        return self.command("get home position", CMD_GET_HOME_POSITION)

    # ---- parameters ----------------------------------------------------------------

    def fetch_params(self) -> None:
        """PARAM_REQUEST_LIST (the table fills in through ParamEvents)."""
        with self._lock:
            for m in self.params.fetch(self._target(), self._clock()):
                self._send(m)

    def set_param(self, name: str, value: float,
                  on_done: Callable[[ParamSetHandle], None] | None = None) -> ParamSetHandle:
        """PARAM_SET; the handle ends on the vehicle's echo (or a timeout)."""
        with self._lock:
            handle, msgs = self.params.set(name, value, self._target(), self._clock(), on_done)
            for m in msgs:
                self._send(m)
            return handle

    # ---- the controller ------------------------------------------------------------

    def set_controller(self, choice: str) -> ControllerHandle:
        """Switch to a controller by CTRL_TYPE number or by the label the vehicle
        announces (``gcs.protocol.controller_select.ControllerSelect``); ValueError for an empty or
        negative choice. A selection in progress is superseded."""
        with self._lock:
            old = self._controller_select
            if old is not None and not old.done:
                old.handle.finish("superseded by a newer controller selection")
            select = ControllerSelect(
                choice, lambda v, done: self.set_param(CTRL_TYPE, float(v), done),
                self.state.ctrl_type, self.state.controller_label)
            self._controller_select = select
            handle = select.start()
            self._controller_settled()
            return handle

    def cycle_controller(self) -> ParamSetHandle:
        """CTRL_TYPE to the next value; if the vehicle refuses it (it has no more
        controllers), back to 0."""
        with self._lock:
            current = self.state.ctrl_type or 0

            def wrap(h: ParamSetHandle) -> None:
                if not h.accepted and h.echo is not None and h.echo != 0.0:
                    self._log("info", f"no CTRL_TYPE {current + 1}: back to CTRL_TYPE 0")
                    self.set_param(CTRL_TYPE, 0.0)

            return self.set_param(CTRL_TYPE, float(current + 1), wrap)

    def _controller_announced(self, label: str) -> None:
        """The vehicle said ``Controller: <label>``."""
        self.state.controller_label = label
        select = self._controller_select
        if select is not None and not select.done:
            select.on_announcement(label)
            self._controller_settled()

    def _controller_settled(self) -> None:
        select = self._controller_select
        if select is not None and select.done:
            self._controller_select = None
            h = select.handle
            self._log("info" if h.accepted else "error", h.message)
