"""The vehicle's core: its state, its clock (``step``) and its events (I/O-free).

``VehicleCore`` holds what the vehicle is doing (mode, arming, the reference source it
follows, the plan's progress, the timers) and advances it: ``step(now_s)`` flies whole
control periods up to ``now_s`` (the clock is always ``k * dt``), in spans that end at
the next timer deadline, and reacts to what each span brought: navigator events, a
landing, a non-finite controller output (the closed loop flies a level sub-hover command
instead; the vehicle switches to LAND), a diverged simulation (back on the ground,
disarmed).  The commands are ``Vehicle``'s (``autopilot.vehicle.vehicle``).
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.control import registry
from autopilot.flight.closed_loop import REASON_DIVERGED, REASON_NONFINITE_CONTROL
from autopilot.flight.filter_health import filter_health, first_fix_fused
from autopilot.flight.flight import Flight
from autopilot.flight.navigator import NavEvent, Navigator
from autopilot.flight.stepping import (
    Chunk,
    ReferenceSource,
    advance_chunk,
    control_index,
    rest_on_ground,
)
from autopilot.flight.targets import TargetSource
from autopilot.mission.areas import FenceSettings, Geofence, RallyPoint, RallySettings, breaches
from autopilot.mission.items.rtl import rtl_item, with_rtl
from autopilot.mission.model import Home, Mission
from autopilot.vehicle import modes
from autopilot.vehicle.ekf_check import EkfCheck
from autopilot.vehicle.events import (
    SEVERITY_CRITICAL,
    SEVERITY_INFO,
    SEVERITY_WARNING,
    Outcome,
    VehicleEvent,
)
from autopilot.vehicle.failsafes import Failsafes, Watch
from autopilot.vehicle.fence_monitor import FenceMonitor
from autopilot.vehicle.mission import MissionRun, MissionState, Plan, Reached
from autopilot.vehicle.modes import LandedState, Mode
from autopilot.vehicle.prearm import prearm_failure
from autopilot.vehicle.settings import VehicleSettings

MAX_CHUNK_S = 0.5
"""Longest span (s) one numba call flies inside ``step`` (keeps events and timers fine)."""


class VehicleCore:
    """The vehicle's state, clock and events, and how a mode or a plan is entered.

    ``Vehicle`` adds the commands; see ``autopilot.vehicle.vehicle``.
    """

    def __init__(self, flight: Flight, home: Home | None = None,
                 settings: VehicleSettings | None = None) -> None:
        self.flight = flight
        self.home = home or Home()
        self.settings = settings or VehicleSettings()
        self.mode = Mode.STABILIZE
        self.armed = False
        self.ready = True
        """False while the flight kernels load (the real-time shell's start): the vehicle
        reports BOOT and refuses to arm, so nothing is flown (``prearm``)."""
        self._converged = False
        self.source: ReferenceSource | None = None
        self.run = MissionRun()
        self.nonfinite_events = 0
        self.last_ref = self._hold_row()
        self.link_time_scale = 1.0
        self._events: list[VehicleEvent] = []
        self._timers = Failsafes()
        self.fence: Geofence | None = None
        self.rally: tuple[RallyPoint, ...] = ()
        self.fence_settings = FenceSettings()
        self.rally_settings = RallySettings()
        self.fence_monitor = FenceMonitor()
        self._ekf = EkfCheck()
        self._say_controller()

    # -- readings -------------------------------------------------------------------

    @property
    def t_s(self) -> float:
        """Simulated time (s), a whole number of control periods."""
        return self.flight.t_s

    @property
    def flying(self) -> bool:
        """True while the closed loop runs (from takeoff until touchdown)."""
        return self.source is not None

    @property
    def landed_state(self) -> LandedState:
        """MAV_LANDED_STATE of the vehicle now."""
        return modes.landed_state(self.source)

    @property
    def gcs_failsafe(self) -> bool:
        """True while the GCS-heartbeat failsafe is active."""
        return self._timers.gcs_lost

    @property
    def plan(self) -> Plan | None:
        """The loaded plan (None: no mission, or one that cannot be flown)."""
        return self.run.plan

    @property
    def mission_state(self) -> MissionState:
        """MISSION_STATE of the loaded plan."""
        return self.run.state

    @property
    def mission_index(self) -> int:
        """The navigator item a start or resume of the plan flies from."""
        return self.run.index

    @property
    def current_step(self) -> int:
        """The plan step that is current (0 without a plan)."""
        return self.run.current_step

    @property
    def servo_pwm(self) -> dict[int, int]:
        """Servo outputs set by DO_SET_SERVO items: channel (1..16) -> PWM (µs)."""
        return self.run.servo_pwm

    def auto_rtl_problem(self) -> str:
        """Why AUTO_RTL (the plan's landing sequence) cannot be flown now ('' if it can)."""
        if not self.flying:
            return "not flying"
        if self.plan is None:
            return self.run.no_plan_text
        if self.plan.land_start_index() is None:
            return "no DO_LAND_START in the mission"
        return ""

    def say(self, text: str, severity: int = SEVERITY_INFO) -> None:
        """Queue a text event (a STATUSTEXT for the ground station)."""
        self._events.append(VehicleEvent("text", self.t_s, text=text, severity=severity))

    def refuse(self, text: str) -> Outcome:
        """Refuse a command: say why (a warning) and return the refusal."""
        self.say(text, SEVERITY_WARNING)
        return Outcome(False, text)

    def take_events(self) -> list[VehicleEvent]:
        """Events since the last call, oldest first."""
        out, self._events = self._events, []
        return out

    @property
    def booting(self) -> bool:
        """True while the vehicle reports BOOT: its kernels load or, with realistic
        sensing, its filter has not yet fused its first GPS fix (``first_fix_fused``;
        once it has, the vehicle stays out of BOOT)."""
        if not self.ready:
            return True
        if not self._converged:
            sensing = self.flight.sensing
            self._converged = sensing is None or first_fix_fused(sensing)
        return not self._converged

    def prearm_failure(self, force: bool = False) -> str:
        """Why arming would be refused now ('' if it would not be)."""
        no_plan = "" if self.plan is not None else self.run.no_plan_text
        return prearm_failure(self.flight, self.mode, self.flying, no_plan,
                              self.settings.arming_check, force,
                              outside_fence=self._breaches_now() != 0, ready=self.ready,
                              first_fix=self.ready and not self.booting)

    # -- time -----------------------------------------------------------------------

    def step(self, now_s: float) -> None:
        """Fly whole control periods until the vehicle's clock reaches ``now_s``."""
        dt = self.flight.dt_s
        target_k = int(math.floor(now_s / dt + 1e-6))
        while True:
            k = control_index(self.flight)
            self._check_timers(k * dt)
            if k >= target_k:
                return
            k_limit = target_k
            deadlines = self._timers.deadlines(self._watch())
            if self.flight.sensing is not None and self.flying:
                deadlines.append(self._ekf.next_s)
            for deadline in deadlines:
                kd = int(math.floor(deadline / dt + 1e-6)) + 1
                if kd > k:
                    k_limit = min(k_limit, kd)
            if self.source is None:  # at rest on the ground
                if self.flight.sensing is not None and self.ready:
                    rest_on_ground(self.flight, k_limit * dt, max_chunk_s=MAX_CHUNK_S)
                else:  # the truth alone: nothing to integrate
                    self.flight.t_s = k_limit * dt
                continue
            chunk = advance_chunk(self.source, self.flight, k_limit * dt,
                                  max_chunk_s=MAX_CHUNK_S)
            self._after_chunk(chunk)

    # -- internals: modes -----------------------------------------------------------

    def _enter(self, mode: Mode) -> None:
        """Switch to ``mode`` (already validated) and start what it flies.  AUTO_RTL asked
        for where it cannot fly (no landing sequence: a failsafe's "Auto DO_LAND_START or
        RTL") is RTL, as ArduCopter falls back."""
        if mode == Mode.AUTO_RTL and self.auto_rtl_problem():
            mode = Mode.RTL
            if mode == self.mode:
                return
        entry = modes.entry(self.mode, mode, self.armed, self.flying,
                            self.settings.cruise_speed_m_s)
        if entry.pause_mission:
            self.run.pause()
        self.mode = mode
        if entry.start_mission:
            self._start_mission(self.run.resume_index())
        if entry.land_start and self.plan is not None:
            self._start_mission(self.plan.land_start_index() or 0)
        if entry.disarm:
            self._set_down()
            self.say("Disarmed")
        if entry.hold:
            self.source = TargetSource.hold(self.t_s, self.flight.est_pos_ned,
                                            self.flight.est_euler_rad[2])
        if entry.fly is not None:
            self._fly_nav(self._with_rally(entry.fly))

    def _fly_nav(self, mission: Mission, index: int = 0) -> list[NavEvent]:
        nav = Navigator(mission, self.settings.nav)
        events = nav.start(self.t_s, self.flight.est_pos_ned, self.flight.est_euler_rad[2],
                           index)
        self.source = nav
        self.run.nav = None
        return events

    def _set_down(self) -> None:
        """Disarm and rest on the ground where the vehicle is (motors off)."""
        if self.mode in modes.MISSION_MODES:
            self.run.pause()
        pos = self.flight.pos_ned
        yaw = self.flight.euler_rad[2]
        if not (np.all(np.isfinite(pos)) and math.isfinite(yaw)):
            pos, yaw = np.zeros(3), 0.0
        self.flight.place(float(pos[0]), float(pos[1]), 0.0, float(yaw))
        self.armed = False
        self.source = None
        self.run.nav = None
        self._timers.idle_since_s = None
        self.last_ref = self._hold_row()

    def _say_controller(self) -> None:
        self.say(f"Controller: {registry.spec(self.flight.controller).label}")

    # -- internals: mission ---------------------------------------------------------

    def _start_mission(self, index: int) -> None:
        plan = self.plan
        if plan is None:
            return
        self._timers.idle_since_s = None
        s = self.settings
        events = self._fly_nav(self._with_rally(plan.flown_mission(s.cruise_speed_m_s,
                                                                  s.acceptance_radius_m)),
                               index)
        self._report(self.run.start(index, self.source, events))

    def _report(self, progress: list[Reached]) -> None:
        for reached in progress:
            self._events += [VehicleEvent("reached", reached.t_s, step=s)
                             for s in reached.steps]
            if reached.complete:
                self.say("Mission complete")

    # -- internals: stepping --------------------------------------------------------

    def _after_chunk(self, chunk: Chunk) -> None:
        res = chunk.result
        if res.steps:
            self.last_ref = chunk.ref[-1].copy()
        if res.reason == REASON_DIVERGED or not np.all(np.isfinite(self.flight.x)):
            self.say("Simulation diverged: vehicle reset on the ground, disarmed",
                     SEVERITY_CRITICAL)
            self.flight.x[:] = 0.0
            self._set_down()
            return
        if self.run.nav is not None and self.source is self.run.nav:
            self._report(self.run.progress(chunk.events))
        if chunk.landed:
            self._set_down()
            self.say("Landed, disarmed")
            return
        if res.nonfinite_control > 0 or res.reason == REASON_NONFINITE_CONTROL:
            self.nonfinite_events += 1
            self.flight.reset_integrators()
            if self.mode != Mode.LAND:
                self.say("Controller output not finite: levelled, switching to LAND",
                         SEVERITY_CRITICAL)
                self._enter(Mode.LAND)

    def _watch(self) -> Watch:
        return Watch(self.settings, self.link_time_scale, self.armed, self.flying, self.mode)

    def _check_timers(self, t: float) -> None:
        self._check_fence(t)
        self._check_ekf(t)
        s = self.settings
        if self._timers.gcs_lost_at(t, self._watch()):
            action = s.gcs_failsafe_action
            self.say(f"Failsafe: no GCS heartbeat for {s.fs_gcs_timeout_s:g} s: "
                     f"{action.name}", SEVERITY_CRITICAL)
            self._enter(action)
        if self._timers.idle_expired(t, self._watch()):
            self._set_down()
            self.say(f"Auto-disarmed: no takeoff within {s.disarm_delay_s:g} s")

    def _check_ekf(self, t: float) -> None:
        """The EKF failsafe (``vehicle.ekf_check``), with realistic sensing only."""
        if self.flight.sensing is None or not self.ready or t < self._ekf.next_s - 1e-9:
            return  # (between two of its 10 Hz looks the check would not look)
        s = self.settings
        what = self._ekf.update(t, filter_health(self.flight.sensing), s.fs_ekf_thresh)
        if what == "cleared":
            self.say("EKF Failsafe Cleared", SEVERITY_CRITICAL)
        if what != "bad":
            return
        self.say("EKF variance", SEVERITY_CRITICAL)
        if (s.fs_ekf_action != 0 and self.armed and self.flying
                and self.mode in modes.POSITION_MODES):
            self.say("EKF Failsafe: changed to Land Mode", SEVERITY_CRITICAL)
            self._enter(Mode.LAND)

    # -- internals: fence and rally points -------------------------------------------

    def _breaches_now(self) -> int:
        """Fences breached at the present position (FENCE_TYPE bits)."""
        n, e, d = self.flight.est_pos_ned.tolist()
        return breaches(n, e, -d, self.fence, self.fence_settings)

    def _check_fence(self, t: float) -> None:
        """Watch the fence (each step and after each chunk): report a new breach and
        switch to FENCE_ACTION's recovery mode when armed in flight."""
        n, e, d = self.flight.est_pos_ned.tolist()
        if not (math.isfinite(n) and math.isfinite(e) and math.isfinite(d)):
            return
        breach = self.fence_monitor.check(t, n, e, -d, self.fence, self.fence_settings,
                                          self.armed and self.flying, self.mode)
        if breach is None or not breach.text:
            return
        self.say(breach.text, SEVERITY_CRITICAL)
        if breach.mode is not None:
            self._enter(breach.mode)

    def _with_rally(self, mission: Mission) -> Mission:
        """``mission`` with its RTL items going to the rally points (and under the fence
        ceiling) as the RALLY_* and FENCE_* settings say."""
        return with_rtl(mission, rtl_item(self.rally, self.rally_settings,
                                          self.fence_settings))

    # -- internals: references ------------------------------------------------------

    def _reference_now(self) -> np.ndarray:
        if self.source is None:
            return self._hold_row()
        return self.source.reference(np.array([self.t_s]))[0]

    def _hold_row(self) -> np.ndarray:
        return TargetSource.hold(self.t_s, self.flight.est_pos_ned,
                                 self.flight.est_euler_rad[2]).reference_at(self.t_s)
