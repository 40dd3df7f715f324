"""The vehicle: flight modes, arming, plans, guided targets and failsafes (I/O-free).

``Vehicle`` is the facade the protocol layer drives: its commands act on the state of
``VehicleCore`` (``core``: state, clock, events).  The other parts have one job each:
``modes`` (ArduCopter's mode numbers and what entering one does), ``prearm``,
``failsafes`` (GCS-heartbeat and idle-disarm timers), ``mission`` (the decoded plan and
the progress through it), ``guided`` (takeoff, reposition and target checks),
``settings`` and ``events``.  A forced disarm in the air puts the vehicle straight down
on the ground (the plant has no free fall without a controller).

Plans: ``load_plan`` takes a decoded ``Plan`` (the protocol layer decodes uploads); AUTO
flies it, and progress is reported in plan steps ("reached" events, ``current_step``).

Time: every command first steps to its ``now_s``, so that it acts then.  The two link
timeouts (GCS heartbeat, guided target) are ``link_time_scale`` times longer in
simulated time: the real-time shell sets it to the speedup, because ground stations send
heartbeats and setpoints on the wall clock (at 20x a 1 Hz heartbeat is 1/20 Hz of
simulated time).  Texts and steps reached are handed out by ``take_events``.
"""

from __future__ import annotations

from dataclasses import replace

from autopilot.flight.targets import TargetSource
from autopilot.mission.areas import FenceSettings, Geofence, RallyPoint, RallySettings
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.model import Mission
from autopilot.vehicle import guided
from autopilot.vehicle.core import VehicleCore
from autopilot.vehicle.events import (
    OK,
    SEVERITY_CRITICAL,
    SEVERITY_INFO,
    SEVERITY_NOTICE,
    SEVERITY_WARNING,
    Outcome,
    VehicleEvent,
)
from autopilot.vehicle.mission import MissionState, Plan
from autopilot.vehicle.modes import LandedState, Mode
from autopilot.vehicle.settings import VehicleSettings
from sim.environment import wind_from_speed

__all__ = ["OK", "SEVERITY_CRITICAL", "SEVERITY_INFO", "SEVERITY_NOTICE", "SEVERITY_WARNING",
           "LandedState", "MissionState", "Mode", "Outcome", "Plan", "Vehicle",
           "VehicleEvent", "VehicleSettings"]


class Vehicle(VehicleCore):
    """A simulated tri-copter with modes, arming, plans and failsafes: the commands."""

    def arm(self, now_s: float, force: bool = False) -> Outcome:
        """Arm after the pre-arm checks (``force`` skips all but a finite state)."""
        self.step(now_s)
        if self.armed:
            return OK
        why = self.prearm_failure(force)
        if why:
            return self.refuse(f"PreArm: {why}")
        self.armed = True
        self._timers.idle_since_s = self.t_s
        self.say("Armed")
        if self.mode == Mode.AUTO:
            self._start_mission(self.run.resume_index())
        return OK

    def disarm(self, now_s: float, force: bool = False) -> Outcome:
        """Disarm on the ground; in the air only with ``force`` (the vehicle is dropped)."""
        self.step(now_s)
        if not self.armed:
            return OK
        if self.flying and not force:
            return self.refuse("Disarm: vehicle is flying (land first)")
        if self.flying:
            self.say("Disarmed in flight: vehicle dropped to the ground", SEVERITY_CRITICAL)
        self._set_down()
        self.say("Disarmed")
        return OK

    def set_mode(self, mode: int, now_s: float) -> Outcome:
        """Change flight mode (ArduCopter number)."""
        self.step(now_s)
        try:
            new = Mode(int(mode))
        except ValueError:
            return self.refuse(f"Mode change: unknown mode {mode}")
        if new == self.mode:
            return OK
        if new == Mode.AUTO and self.plan is None:
            return self.refuse(f"Mode change to AUTO refused: {self.run.no_plan_text}")
        if new == Mode.AUTO_RTL and self.auto_rtl_problem():
            return self.refuse(f"Mode change to AUTO_RTL refused: {self.auto_rtl_problem()}")
        self._enter(new)
        return OK

    def takeoff(self, alt_m: float, now_s: float) -> Outcome:
        """Climb vertically to ``alt_m`` above home (GUIDED, armed, on the ground)."""
        self.step(now_s)
        why = guided.takeoff_problem(alt_m)
        if why:
            return self.refuse(why)
        if self.mode != Mode.GUIDED:
            return self.refuse("Takeoff: switch to GUIDED first")
        if not self.armed:
            return self.refuse("Takeoff: not armed")
        if self.flying:
            return self.refuse("Takeoff: already flying")
        self._fly_nav(Mission("takeoff", (Takeoff(alt_m=float(alt_m)),)))
        self._timers.idle_since_s = None
        return OK

    def start_mission(self, now_s: float, first_step: int | None = None) -> Outcome:
        """Start AUTO, from ``first_step`` if given, else resume or restart."""
        self.step(now_s)
        if self.plan is None:
            return self.refuse(f"Mission start refused: {self.run.no_plan_text}")
        if first_step is not None and first_step > 0:
            result = self.set_mission_current(first_step, now_s)
            if not result.ok:
                return result
        if self.mode == Mode.AUTO:
            done = self.mission_state == MissionState.COMPLETE
            if self.armed and (self.run.nav is None or done):
                self._start_mission(self.run.resume_index())
            return OK
        self._enter(Mode.AUTO)
        return OK

    def set_mission_current(self, step: int, now_s: float, reset: bool = False) -> Outcome:
        """Make plan ``step`` current (0 with ``reset``); in a flying AUTO mission, go there."""
        self.step(now_s)
        plan = self.plan
        if plan is None:
            return self.refuse(f"Set current refused: {self.run.no_plan_text}")
        if reset:
            step = 0
        if not 0 <= step < plan.length:
            return self.refuse(f"Set current refused: no step {step} "
                               f"(steps 0..{plan.length - 1})")
        index = self.run.set_current(step)
        if self.mode == Mode.AUTO and self.flying:
            self._start_mission(index)
        elif self.mission_state == MissionState.COMPLETE or reset:
            self.run.state = MissionState.NOT_STARTED
        return OK

    def load_plan(self, plan: Plan | None, now_s: float, error: str = "",
                  resume_step: int | None = None) -> Outcome:
        """Take a newly stored mission: ``plan``, or None with ``error`` saying why the
        stored mission cannot be flown ('' for no mission at all).

        A mission flying in AUTO goes on with the new plan at ``resume_step`` (default:
        the current step); without a plan AUTO gives way to LOITER.
        """
        self.step(now_s)
        resume = self.current_step if resume_step is None else resume_step
        was_flying_auto = self.run.load(plan, error) and self.mode == Mode.AUTO
        result = OK
        if plan is None and error:
            result = Outcome(False, f"Mission not flyable: {error}")
            self.say(result.text, SEVERITY_WARNING)
        if plan is None:
            if self.mode == Mode.AUTO:
                self.say("Mission gone: LOITER", SEVERITY_WARNING)
                self._enter(Mode.LOITER)
        elif was_flying_auto:
            self._start_mission(plan.index_of(resume))
        return result

    def set_target(self, now_s: float, pos_ned: tuple[float, float, float] | None = None,
                   vel_ned: tuple[float, float, float] | None = None,
                   acc_ned: tuple[float, float, float] | None = None,
                   yaw_rad: float | None = None,
                   yaw_rate_rad_s: float | None = None) -> Outcome:
        """Follow a guided/offboard setpoint (GUIDED, flying); None fields are ignored.

        Without a position the target starts from the present reference point and moves
        with the velocity; without a yaw it keeps the present heading (turning at the
        yaw rate if one is given).  Refusals return a reason but emit no text (targets
        come at high rates).
        """
        self.step(now_s)
        if self.mode != Mode.GUIDED:
            return Outcome(False, "targets are only followed in GUIDED")
        if not self.flying:
            return Outcome(False, "not flying")
        why = guided.target_problem(pos_ned, vel_ned, acc_ned, yaw_rad, yaw_rate_rad_s)
        if why:
            return Outcome(False, why)
        target = guided.make_target(self.t_s, self._reference_now(), pos_ned, vel_ned,
                                    acc_ned, yaw_rad, yaw_rate_rad_s,
                                    self.settings.target_timeout_s * self.link_time_scale)
        if isinstance(self.source, TargetSource):
            self.source.set_target(target)
        else:
            self.source = TargetSource(target)
        return OK

    def reposition(self, now_s: float, north_m: float, east_m: float, alt_m: float | None,
                   speed_m_s: float | None = None, yaw_deg: float | None = None,
                   change_mode: bool = True) -> Outcome:
        """DO_REPOSITION: fly to a point at ``speed_m_s`` (cruise speed if None), hold there."""
        self.step(now_s)
        why = guided.reposition_problem(north_m, east_m, alt_m, speed_m_s, yaw_deg)
        if why:
            return self.refuse(why)
        if speed_m_s is not None and speed_m_s <= 0:
            speed_m_s = None
        if not (self.armed and self.flying):
            return self.refuse("Reposition: not flying")
        if self.mode != Mode.GUIDED:
            if not change_mode:
                return self.refuse("Reposition: not in GUIDED")
            self._enter(Mode.GUIDED)
        alt = -self.flight.pos_ned[2] if alt_m is None else alt_m
        speed = self.settings.cruise_speed_m_s if speed_m_s is None else speed_m_s
        self._fly_nav(guided.reposition_mission(north_m, east_m, alt, speed, yaw_deg,
                                                self.settings.acceptance_radius_m))
        return OK

    def set_servo(self, channel: float, pwm_us: float, now_s: float) -> Outcome:
        """MAV_CMD_DO_SET_SERVO: set output ``channel`` (1..16) to ``pwm_us``; the motor
        and tail-servo outputs (1, 2, 4, 7) are refused, as ArduPilot refuses them."""
        self.step(now_s)
        why = self.run.set_servo(channel, pwm_us)
        return self.refuse(f"Set servo refused: {why}") if why else OK

    def gcs_heartbeat(self, now_s: float) -> None:
        """A ground station's heartbeat arrived at ``now_s``."""
        self.step(now_s)
        if self._timers.heartbeat(self.t_s):
            self.say("GCS heartbeat regained", SEVERITY_NOTICE)

    # -- settings -------------------------------------------------------------------

    def apply_settings(self, settings: VehicleSettings) -> None:
        """New behaviour settings (a plan without its own speed or radius uses them from
        its next start)."""
        self.settings = settings

    def set_fence(self, fence: Geofence | None, now_s: float) -> None:
        """A newly stored geofence (None or empty: none); checked from now on."""
        self.step(now_s)
        self.fence = None if fence is None or fence.empty else fence

    def set_rally(self, points: tuple[RallyPoint, ...], now_s: float) -> None:
        """Newly stored rally points; an RTL started from now on may go to one."""
        self.step(now_s)
        self.rally = tuple(points)

    def apply_fence_settings(self, fence: FenceSettings | None = None,
                             rally: RallySettings | None = None) -> None:
        """New FENCE_* / RALLY_* settings (None keeps the present ones)."""
        if fence is not None:
            self.fence_settings = fence
        if rally is not None:
            self.rally_settings = rally

    def announce_controller(self) -> None:
        """Say ``Controller: <label>`` again (ArduPilot's banner, on request)."""
        self._say_controller()

    def set_controller(self, name: str) -> None:
        """Switch control law now (integrators restart from zero); a change is announced
        as ``Controller: <label>``."""
        changed = name != self.flight.controller
        self.flight.set_controller(name)
        if changed:
            self._say_controller()

    def set_wind(self, speed_m_s: float, from_deg: float) -> None:
        """Mean wind speed (m/s) blowing from ``from_deg`` (0 = north), gusts 30 %."""
        env = self.flight.params.environment
        new = replace(wind_from_speed(speed_m_s, from_deg), drag_n_per_m_s=env.drag_n_per_m_s,
                      mass_scale=env.mass_scale, inertia_scale=env.inertia_scale)
        self.flight.params = replace(self.flight.params, environment=new)
