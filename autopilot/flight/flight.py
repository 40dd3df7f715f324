"""One simulated vehicle's numeric state, advanced a chunk of control periods at a time.

``Flight`` owns the plant state, the controller state, the packed parameter arrays and
simulated time.  ``advance`` runs ``closed_loop.run_closed_loop`` over a reference chunk;
the offline flyer, the real-time autopilot and the tests all step vehicles through it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from autopilot.control import registry
from autopilot.control.allocation import hover_trim, mix
from autopilot.control.gains import ControlSettings, Gains, default_gains, pack_control_settings
from autopilot.control.layout import CTRL_STATE_SIZE
from autopilot.estimation.output_predictor import NAV_SIZE
from autopilot.flight.closed_loop import (
    LOG_ROTORS,
    LOG_SIZE,
    LOG_TILT,
    LOG_U,
    STOP_LANDED,
    STOP_NONE,
    run_closed_loop,
)
from autopilot.flight.sensed_loop import run_sensed_loop
from autopilot.flight.sensing import SensingState
from sim.environment import wind_series
from sim.layout import PLANT_FULL, PLANT_NAMES, STATE_SIZE
from sim.params import SimParams, pack_plant_params
from sim.rigid_body import body_rates_to_euler_rates, euler_to_quat, quat_to_euler
from sim.sensor_params import SensorParams


@dataclass
class ChunkResult:
    """What one ``advance`` call did: periods flown, why it stopped, its log rows."""

    steps: int
    reason: int
    nonfinite_control: int
    log: np.ndarray
    estimate: np.ndarray = field(default_factory=lambda: np.zeros((0, NAV_SIZE)))
    """Realistic sensing: the estimate per period (position, velocity, quaternion)."""


@dataclass
class Flight:
    """A simulated tri-copter: plant + controller, at simulated time ``t_s``."""

    plant: str = "paper"
    controller: str = registry.DEFAULT
    params: SimParams = field(default_factory=SimParams)
    settings: ControlSettings = field(default_factory=ControlSettings)
    gains: dict[str, Gains] = field(default_factory=dict)
    rng: np.random.Generator | None = None
    t_s: float = 0.0
    sensors: SensorParams | None = None
    """None: the controllers read the true state (ideal sensing); else they fly on the
    filter's estimate from these sensors (``flight.sensed_loop``)."""

    def __post_init__(self) -> None:
        if self.plant not in PLANT_NAMES:
            raise ValueError(f"unknown plant '{self.plant}' (paper or full)")
        self._ctrl_type = registry.spec(self.controller).ctrl_type
        for name in registry.names():
            if name not in self.gains:  # (setdefault would read the file every time)
                self.gains[name] = default_gains(name)
        self.plant_kind = PLANT_NAMES[self.plant]
        self.pp = pack_plant_params(self.params)
        self.cs = pack_control_settings(self.params, self.settings, self.plant)
        self.x = np.zeros(STATE_SIZE[self.plant_kind])
        self.cstate = np.zeros(CTRL_STATE_SIZE)
        self._gust = np.zeros(3)
        self.last_u = np.zeros(4)
        self.last_act = np.zeros(4)
        self._rest_s = np.zeros(3)
        self._packed_gains: tuple[Gains | None, np.ndarray] = (None, np.zeros(0))
        self.sensing: SensingState | None = None
        if self.sensors is not None:
            # a stream of its own (spawned: the gusts' draws are those of an ideal flight)
            rng = self.rng.spawn(1)[0] if self.rng is not None else np.random.default_rng(0)
            self.sensing = SensingState.create(self.sensors, rng, self.dt_s)
        self.place(0.0, 0.0, 0.0, 0.0)

    @property
    def dt_s(self) -> float:
        """Control period (s)."""
        return self.params.control_dt_s

    @property
    def substeps(self) -> int:
        """Plant RK4 steps per control period."""
        return self.params.substeps

    def place(self, north_m: float, east_m: float, alt_m: float, yaw_rad: float) -> None:
        """Put the vehicle at rest at a position (on the ground if alt 0), motors idle."""
        self.x[:] = 0.0
        self.x[0], self.x[1], self.x[2] = north_m, east_m, -alt_m
        if self.plant_kind == PLANT_FULL:
            trim_x, _ = hover_trim(self.cs, yaw_rad)
            if alt_m > 0:
                self.x[6:] = trim_x[6:]
            else:
                self.x[6:10] = euler_to_quat(0.0, 0.0, yaw_rad)
                self.x[16] = trim_x[16]
        else:
            self.x[8] = yaw_rad
        self.cstate[:] = 0.0
        if self.sensing is not None:
            self.sensing.start(self.x[0:3], self.x[3:6], np.array(self.quaternion))

    def set_controller(self, name: str) -> None:
        """Switch control law: its integrators restart from zero, the shaped attitude
        target (``cstate[6:10]``, common to every law) carries over, so the switch does
        not step the commanded attitude (the full plant hovers rolled against its tail)."""
        self._ctrl_type = registry.spec(name).ctrl_type
        self.controller = name
        self.cstate[0:6] = 0.0

    def set_gains(self, gains: Gains) -> None:
        """Replace one controller's gains."""
        self.gains[gains.controller] = gains

    def reset_integrators(self) -> None:
        """Zero every integrator (after a failsafe or a mode change)."""
        self.cstate[:] = 0.0

    def advance(self, ref: np.ndarray, log: bool = True, stop_rule: int = STOP_NONE,
                stop_arg: tuple[float, float] = (0.0, 0.0)) -> ChunkResult:
        """Fly ``len(ref)`` control periods (fewer if a stop rule fires)."""
        n = ref.shape[0]
        env = self.params.environment
        if env.gust_std_m_s > 0.0 and self.rng is not None:
            wind, self._gust = wind_series(n, self.dt_s, env, self.rng, self._gust)
        else:  # constant: one row, which the kernels read for every period
            wind = (np.asarray(env.wind_ned_m_s, dtype=float) + self._gust).reshape(1, 3)
        out = np.zeros((n if log else 0, LOG_SIZE))
        status = np.zeros(3, dtype=np.int64)
        g = self._gains_array()
        self._rest_s[0], self._rest_s[1] = stop_arg
        if stop_rule != STOP_LANDED:
            self._rest_s[2] = 0.0
        est = np.zeros((0, NAV_SIZE))
        if self.sensing is None:
            run_closed_loop(self.plant_kind, self._ctrl_type, self.x, self.cstate,
                            self.pp, g, self.cs, np.ascontiguousarray(ref), wind, self.dt_s,
                            self.substeps, out, stop_rule, self._rest_s, status)
        else:
            normals = self.sensing.normals(n)
            est = np.zeros((n if log else 0, NAV_SIZE))
            run_sensed_loop(self.plant_kind, self._ctrl_type, self.x, self.cstate,
                            self.pp, g, self.cs, np.ascontiguousarray(ref), wind, self.dt_s,
                            self.substeps, out, stop_rule, self._rest_s, status,
                            self.sensing, normals, est)
            self.sensing.keep_unused(normals, int(status[0]))
        steps = int(status[0])
        self.t_s += steps * self.dt_s
        if log and steps:
            self.last_u = out[steps - 1, LOG_U:LOG_U + 4].copy()
            self.last_act = out[steps - 1, LOG_ROTORS:LOG_TILT + 1].copy()
        return ChunkResult(steps, int(status[1]), int(status[2]), out[:steps], est[:steps])

    def _gains_array(self) -> np.ndarray:
        """The flying controller's gains as the kernels take them, packed once per
        ``Gains`` object (gains are immutable: a change is a new object)."""
        gains = self.gains[self.controller]
        if self._packed_gains[0] is not gains:
            self._packed_gains = (gains, gains.as_array())
        return self._packed_gains[1]

    # -- readings -------------------------------------------------------------------

    def actuator_outputs(self) -> tuple[np.ndarray, float]:
        """The last period's actuator commands: rotor speeds (3,) rad/s and tail tilt rad.

        The full plant's are logged each period; the paper plant flies U1..U4 directly,
        so its are what the allocation (``control.allocation.mix``) makes of the last U.
        Zeros before the first logged period.
        """
        act = self.last_act.copy()
        if self.plant_kind != PLANT_FULL and np.any(self.last_u):
            mix(np.ascontiguousarray(self.last_u, dtype=float), self.cs, act)
        return act[0:3], float(act[3])

    @property
    def pos_ned(self) -> np.ndarray:
        return self.x[0:3].copy()

    @property
    def vel_ned(self) -> np.ndarray:
        return self.x[3:6].copy()

    @property
    def euler_rad(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) in rad."""
        if self.plant_kind == PLANT_FULL:
            return quat_to_euler(self.x[6], self.x[7], self.x[8], self.x[9])
        return float(self.x[6]), float(self.x[7]), float(self.x[8])

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """Attitude quaternion (w, x, y, z), body FRD to NED."""
        if self.plant_kind == PLANT_FULL:
            return tuple(float(v) for v in self.x[6:10])
        return euler_to_quat(*self.euler_rad)

    @property
    def body_rates_rad_s(self) -> tuple[float, float, float]:
        """Body rates p, q, r (rad/s); the paper plant's Euler rates stand in for them."""
        if self.plant_kind == PLANT_FULL:
            return float(self.x[10]), float(self.x[11]), float(self.x[12])
        return float(self.x[9]), float(self.x[10]), float(self.x[11])

    @property
    def euler_rates_rad_s(self) -> tuple[float, float, float]:
        if self.plant_kind == PLANT_FULL:
            r, p, _ = self.euler_rad
            return body_rates_to_euler_rates(r, p, self.x[10], self.x[11], self.x[12])
        return float(self.x[9]), float(self.x[10]), float(self.x[11])

    # -- what the vehicle believes: the estimate with realistic sensing, else the truth

    @property
    def est_pos_ned(self) -> np.ndarray:
        """Position NED (m) the controllers and the navigator fly on."""
        return self.sensing.nav[0:3].copy() if self.sensing is not None else self.pos_ned

    @property
    def est_vel_ned(self) -> np.ndarray:
        """Velocity NED (m/s) the controllers and the navigator fly on."""
        return self.sensing.nav[3:6].copy() if self.sensing is not None else self.vel_ned

    @property
    def est_euler_rad(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) rad the controllers fly on."""
        if self.sensing is None:
            return self.euler_rad
        return quat_to_euler(*self.sensing.nav[6:10])

    @property
    def est_quaternion(self) -> tuple[float, float, float, float]:
        """Attitude quaternion (w, x, y, z) the controllers fly on."""
        if self.sensing is None:
            return self.quaternion
        return tuple(float(v) for v in self.sensing.nav[6:10])

    @property
    def est_body_rates_rad_s(self) -> tuple[float, float, float]:
        """Body rates (rad/s) the controllers fly on: the gyro less the filter's bias."""
        if self.sensing is None:
            return self.body_rates_rad_s
        return self.sensing.body_rates()

    @property
    def sensing_name(self) -> str:
        """"ideal" (the true state) or "realistic" (sensors and the filter)."""
        return "ideal" if self.sensing is None else "realistic"

    @property
    def altitude_m(self) -> float:
        return float(-self.x[2])

    @property
    def hover_thrust_n(self) -> float:
        return self.params.airframe.mass_kg * self.params.airframe.gravity_m_s2

    def heading_deg(self) -> float:
        """Heading 0..360 deg."""
        return math.degrees(self.euler_rad[2]) % 360.0
