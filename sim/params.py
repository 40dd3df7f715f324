"""Vehicle and environment parameters: frozen dataclasses in SI units, Table 1 defaults.

``load_sim_params(path)`` builds them from YAML; ``pack_plant_params`` flattens them
into the float64 array the numba kernels read (indices in ``P_*`` constants).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml


@dataclass(frozen=True)
class Airframe:
    """Rigid-body constants (Table 1)."""

    mass_kg: float = 0.814
    ixx_kg_m2: float = 0.043
    iyy_kg_m2: float = 0.048
    izz_kg_m2: float = 0.077
    arm_m: float = 0.15
    gravity_m_s2: float = 9.8


@dataclass(frozen=True)
class Rotors:
    """Rotor, motor and tail-servo model of the full plant (docs/design.md section 5)."""

    kf_n_per_rad2_s2: float = 5.5e-6
    km_nm_per_rad2_s2: float = 1.3e-7
    omega_max_rad_s: float = 1050.0
    motor_tau_s: float = 0.03
    servo_limit_rad: float = math.radians(30.0)
    servo_rate_rad_s: float = math.radians(250.0)
    servo_tau_s: float = 0.02
    front_angle_rad: float = math.radians(60.0)


@dataclass(frozen=True)
class Environment:
    """Wind, drag, robustness scale factors and the ground."""

    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std_m_s: float = 0.0
    gust_tau_s: float = 2.0
    drag_n_per_m_s: float = 0.25
    mass_scale: float = 1.0
    inertia_scale: float = 1.0


@dataclass(frozen=True)
class Limits:
    """Control output limits shared by every controller (paper plant saturates U directly)."""

    tilt_max_rad: float = math.radians(30.0)
    thrust_max_n: float = 18.19
    roll_torque_max_nm: float = 0.5
    pitch_torque_max_nm: float = 0.5
    yaw_torque_max_nm: float = 0.15


@dataclass(frozen=True)
class SimParams:
    """Everything the plant needs; rates in seconds per step."""

    airframe: Airframe = field(default_factory=Airframe)
    rotors: Rotors = field(default_factory=Rotors)
    environment: Environment = field(default_factory=Environment)
    limits: Limits = field(default_factory=Limits)
    plant_dt_s: float = 0.001
    control_dt_s: float = 0.002

    @property
    def substeps(self) -> int:
        """Plant steps per control step."""
        return max(1, round(self.control_dt_s / self.plant_dt_s))


# Indices into the packed plant parameter array (float64).
P_MASS = 0
P_IXX = 1
P_IYY = 2
P_IZZ = 3
P_ARM = 4
P_G = 5
P_KF = 6
P_KM = 7
P_WMAX = 8
P_MOTOR_TAU = 9
P_SERVO_LIM = 10
P_SERVO_RATE = 11
P_SERVO_TAU = 12
P_FRONT_ANGLE = 13
P_DRAG = 14
P_TILT_MAX = 15
P_U1_MAX = 16
P_U2_MAX = 17
P_U3_MAX = 18
P_U4_MAX = 19
P_FRONT_SIN = 20  # sin and cos of the front-arm angle, precomputed
P_FRONT_COS = 21
P_SIZE = 22


def pack_plant_params(p: SimParams) -> np.ndarray:
    """Flatten ``p`` into a float64 array indexed by the ``P_*`` constants.

    Mass and inertia scale factors are applied here, so the plant sees the perturbed
    vehicle while the controllers keep their nominal model (packed on the control side,
    from the unscaled parameters).
    """
    a, r, e, lim = p.airframe, p.rotors, p.environment, p.limits
    out = np.zeros(P_SIZE)
    out[P_MASS] = a.mass_kg * e.mass_scale
    out[P_IXX] = a.ixx_kg_m2 * e.inertia_scale
    out[P_IYY] = a.iyy_kg_m2 * e.inertia_scale
    out[P_IZZ] = a.izz_kg_m2 * e.inertia_scale
    out[P_ARM] = a.arm_m
    out[P_G] = a.gravity_m_s2
    out[P_KF] = r.kf_n_per_rad2_s2
    out[P_KM] = r.km_nm_per_rad2_s2
    out[P_WMAX] = r.omega_max_rad_s
    out[P_MOTOR_TAU] = r.motor_tau_s
    out[P_SERVO_LIM] = r.servo_limit_rad
    out[P_SERVO_RATE] = r.servo_rate_rad_s
    out[P_SERVO_TAU] = r.servo_tau_s
    out[P_FRONT_ANGLE] = r.front_angle_rad
    out[P_FRONT_SIN] = math.sin(r.front_angle_rad)
    out[P_FRONT_COS] = math.cos(r.front_angle_rad)
    out[P_DRAG] = e.drag_n_per_m_s
    out[P_TILT_MAX] = lim.tilt_max_rad
    out[P_U1_MAX] = lim.thrust_max_n
    out[P_U2_MAX] = lim.roll_torque_max_nm
    out[P_U3_MAX] = lim.pitch_torque_max_nm
    out[P_U4_MAX] = lim.yaw_torque_max_nm
    return out


def dataclass_from_mapping(cls: type, data: Any, where: str) -> Any:
    """Construct dataclass ``cls`` from a mapping, rejecting unknown or non-numeric keys."""
    if data is None:
        return cls()
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(data).__name__}")
    names = {f.name: f for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key not in names:
            raise ValueError(f"{where}: unknown key '{key}' (allowed: {', '.join(names)})")
        if key == "wind_ned_m_s":
            if not (isinstance(value, list | tuple) and len(value) == 3):
                raise ValueError(f"{where}: '{key}' must be a list of 3 numbers")
            value = tuple(float(v) for v in value)
            if not all(math.isfinite(v) for v in value):
                raise ValueError(f"{where}: '{key}' must be finite")
        else:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{where}: '{key}' must be a number")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"{where}: '{key}' must be finite")
        kwargs[key] = value
    return cls(**kwargs)


def sim_params_from_dict(data: dict[str, Any], where: str = "params") -> SimParams:
    """Build ``SimParams`` from a mapping with optional sections; unknown keys are errors."""
    sections = {"airframe": Airframe, "rotors": Rotors, "environment": Environment,
                "limits": Limits}
    kwargs: dict[str, Any] = {}
    for key, value in (data or {}).items():
        if key in sections:
            kwargs[key] = dataclass_from_mapping(sections[key], value, f"{where}: {key}")
        elif key in ("plant_dt_s", "control_dt_s"):
            kwargs[key] = float(value)
            if not kwargs[key] > 0:
                raise ValueError(f"{where}: '{key}' must be positive")
        else:
            raise ValueError(f"{where}: unknown section '{key}'")
    return SimParams(**kwargs)


def load_sim_params(path: str | Path) -> SimParams:
    """Load ``SimParams`` from a YAML file (any section may be omitted)."""
    text = Path(path).read_text()
    return sim_params_from_dict(yaml.safe_load(text) or {}, where=str(path))
