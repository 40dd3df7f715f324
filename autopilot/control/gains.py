"""Controller gains and settings: frozen dataclasses, one YAML loader, packing for kernels.

A gains file has a section per registered controller (``control.registry``), each with
one entry per channel (x, y, z, roll, pitch, yaw) holding that controller's terms and an
optional ``tuning:`` header, for example::

    pid:
      tuning: {method: pso, ...}
      x: {kp: 8.0, ki: 2.0, kd: 5.0}
    ibsm:
      x: {lambda: 4.0, c: 4.0, k1: 0.2, k2: 2.0}
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from autopilot.control import registry
from autopilot.control.allocation import hover_trim, pack_allocation
from autopilot.control.layout import (
    C_ACC_FF,
    C_BOUNDARY,
    C_G,
    C_GROUND_IDLE,
    C_HEADING_FRAME,
    C_IMAX_ATT,
    C_IMAX_POS,
    C_IXX,
    C_IYY,
    C_IZZ,
    C_LEASH_XY,
    C_LEASH_Z,
    C_MASS,
    C_OUTER,
    C_ROLL_TRIM,
    C_SIZE,
    C_TILT_ACC_MAX,
    C_TILT_MAX,
    C_TILT_RATE_MAX,
    C_TILT_TC,
    C_U1_MAX,
    C_U2_MAX,
    C_U3_MAX,
    C_U4_MAX,
    CHANNELS,
    GAINS_SIZE,
)
from sim.params import SimParams
from sim.rigid_body import quat_to_euler

# Gain terms per controller, from the registry.
TERMS: dict[str, tuple[str, ...]] = {s.name: s.terms for s in registry.CONTROLLERS}


class GainsFileError(ValueError):
    """A gains file that cannot be used; the message names the file, section and key."""


@dataclass(frozen=True)
class Gains:
    """Gains of one controller: ``values[channel][term]``, channels in eq. 40's order."""

    controller: str
    values: tuple[tuple[float, ...], ...]
    tuning: dict[str, Any] = field(default_factory=dict, compare=False)

    def as_array(self) -> np.ndarray:
        """Flat float64 (24,) array: the controller's terms channel by channel, zero padded."""
        out = np.zeros(GAINS_SIZE)
        flat = [v for row in self.values for v in row]
        out[:len(flat)] = flat
        return out

    def get(self, channel: str, term: str) -> float:
        """One gain by channel and term name."""
        return self.values[CHANNELS.index(channel)][TERMS[self.controller].index(term)]

    def replace(self, channel: str, term: str, value: float) -> Gains:
        """A copy with one gain changed."""
        ci, ti = CHANNELS.index(channel), TERMS[self.controller].index(term)
        rows = [list(r) for r in self.values]
        rows[ci][ti] = float(value)
        return Gains(self.controller, tuple(tuple(r) for r in rows), dict(self.tuning))

    @staticmethod
    def from_vector(controller: str, vec: np.ndarray, tuning: dict[str, Any] | None = None
                    ) -> Gains:
        """Gains from a flat vector laid out as ``as_array`` (first 18 or 24 entries)."""
        n = len(TERMS[controller])
        rows = tuple(tuple(float(vec[i * n + j]) for j in range(n)) for i in range(6))
        return Gains(controller, rows, dict(tuning or {}))


@dataclass(frozen=True)
class ControlSettings:
    """Settings of the control laws beyond their gains."""

    acc_feedforward: bool = True
    boundary_width: float = 1.0
    integral_limit_pos_m_s2: float = 3.0
    integral_limit_att_rad_s2: float = 5.0
    outer_loop: bool = True
    # Attitude-target shaping (``common.shape_tilt``); tilt_accel_max 0 turns it off.
    tilt_accel_max_rad_s2: float = 6.0
    tilt_rate_max_rad_s: float = 3.0
    tilt_input_tc_s: float = 0.15
    # Position error leash (``common.leashed_errors``); 0 turns it off.
    leash_xy_m: float = 2.0
    leash_z_m: float = 2.0
    # Resting on the ground and asked for less than this fraction of the hover thrust:
    # the rotors stop and the integrators reset (``closed_loop.closed_loop_step``).
    ground_idle_thrust_fraction: float = 0.5

    def __post_init__(self) -> None:
        for name in ("boundary_width", "tilt_rate_max_rad_s", "tilt_input_tc_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        for name in ("integral_limit_pos_m_s2", "integral_limit_att_rad_s2",
                     "tilt_accel_max_rad_s2", "leash_xy_m", "leash_z_m",
                     "ground_idle_thrust_fraction"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")


def pack_control_settings(params: SimParams, settings: ControlSettings,
                          plant: str = "paper") -> np.ndarray:
    """Float64 (C_SIZE,) array for the kernels; the controller's model is nominal.

    On the ``full`` plant x/y commands turn with the heading (``C_HEADING_FRAME``; the
    paper plant's eqs. 4-5 are written for psi = 0) and it carries the airframe roll
    trim: the tail rotor's side force needs a standing roll of about -3 deg to hover,
    known from the nominal model as ArduPilot's AHRS_TRIM_X is.  Flight and the tuner
    both build their settings here.
    """
    a, lim = params.airframe, params.limits
    cs = np.zeros(C_SIZE)
    cs[C_TILT_MAX] = lim.tilt_max_rad
    cs[C_U1_MAX] = lim.thrust_max_n
    cs[C_U2_MAX] = lim.roll_torque_max_nm
    cs[C_U3_MAX] = lim.pitch_torque_max_nm
    cs[C_U4_MAX] = lim.yaw_torque_max_nm
    cs[C_ACC_FF] = 1.0 if settings.acc_feedforward else 0.0
    cs[C_OUTER] = 1.0 if settings.outer_loop else 0.0
    cs[C_BOUNDARY] = settings.boundary_width
    cs[C_IMAX_POS] = settings.integral_limit_pos_m_s2
    cs[C_IMAX_ATT] = settings.integral_limit_att_rad_s2
    cs[C_MASS] = a.mass_kg
    cs[C_IXX] = a.ixx_kg_m2
    cs[C_IYY] = a.iyy_kg_m2
    cs[C_IZZ] = a.izz_kg_m2
    cs[C_G] = a.gravity_m_s2
    cs[C_TILT_ACC_MAX] = settings.tilt_accel_max_rad_s2
    cs[C_TILT_RATE_MAX] = settings.tilt_rate_max_rad_s
    cs[C_TILT_TC] = settings.tilt_input_tc_s
    cs[C_LEASH_XY] = settings.leash_xy_m
    cs[C_LEASH_Z] = settings.leash_z_m
    cs[C_GROUND_IDLE] = settings.ground_idle_thrust_fraction
    pack_allocation(params, cs)
    if plant == "full":
        cs[C_HEADING_FRAME] = 1.0
        trim_x, _ = hover_trim(cs)
        cs[C_ROLL_TRIM] = quat_to_euler(trim_x[6], trim_x[7], trim_x[8], trim_x[9])[0]
    return cs


def parse_gains_section(controller: str, data: Any, where: str) -> Gains:
    """Build ``Gains`` from one YAML section, naming ``where`` in every error."""
    if controller not in TERMS:
        raise GainsFileError(f"{where}: unknown controller '{controller}' "
                             f"({registry.choices_text()})")
    if not isinstance(data, dict):
        raise GainsFileError(f"{where}: section '{controller}' must be a mapping")
    terms = TERMS[controller]
    tuning = data.get("tuning", {}) or {}
    unknown = set(data) - set(CHANNELS) - {"tuning"}
    if unknown:
        raise GainsFileError(f"{where}: {controller}: unknown key '{sorted(unknown)[0]}' "
                             f"(allowed: {', '.join(CHANNELS)}, tuning)")
    rows = []
    for ch in CHANNELS:
        entry = data.get(ch)
        if not isinstance(entry, dict):
            raise GainsFileError(f"{where}: {controller}: channel '{ch}' is missing")
        extra = set(entry) - set(terms)
        if extra:
            raise GainsFileError(f"{where}: {controller}.{ch}: unknown key "
                                 f"'{sorted(extra)[0]}' (allowed: {', '.join(terms)})")
        row = []
        for t in terms:
            v = entry.get(t)
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise GainsFileError(f"{where}: {controller}.{ch}.{t} must be a number")
            if not math.isfinite(v) or v < 0:
                raise GainsFileError(f"{where}: {controller}.{ch}.{t} must be finite and >= 0")
            row.append(float(v))
        rows.append(tuple(row))
    return Gains(controller, tuple(rows), dict(tuning))


def load_gains_file(path: str | Path) -> dict[str, Gains]:
    """All controller sections of a gains YAML file."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise GainsFileError(f"{p}: no such gains file") from None
    except yaml.YAMLError as exc:
        raise GainsFileError(f"{p}: invalid YAML: {exc}") from None
    if not isinstance(data, dict) or not (set(data) & set(TERMS)):
        *rest, last = (f"'{n}'" for n in registry.names())
        raise GainsFileError(f"{p}: expected a {', '.join(rest)} and/or {last} section")
    unknown = set(data) - set(TERMS)
    if unknown:
        raise GainsFileError(f"{p}: unknown section '{sorted(unknown)[0]}'")
    return {c: parse_gains_section(c, data[c], str(p)) for c in data}


@functools.lru_cache(maxsize=64)
def _load_unchanged(path: str, mtime_ns: int, size: int) -> dict[str, Gains]:
    """``load_gains_file`` of ``path`` as it was at that modification time and size."""
    return load_gains_file(path)


def load_gains_file_once(path: str | Path) -> dict[str, Gains]:
    """``load_gains_file``, read again only when the file has changed (modification time
    or size).  A shipped gains file with its tuning header takes 21-32 ms to parse, and
    every ``Flight`` needs every controller's gains: a campaign flight spent about a
    third of its time reading them.  Gains are frozen; the result must not be mutated."""
    try:
        st = Path(path).stat()
    except FileNotFoundError:
        raise GainsFileError(f"{path}: no such gains file") from None
    return _load_unchanged(str(path), st.st_mtime_ns, st.st_size)


def default_gains(controller: str) -> Gains:
    """The gains shipped with the package for ``controller``."""
    ref = resources.files("autopilot") / "gains" / registry.spec(controller).gains_file
    with resources.as_file(ref) as path:
        return load_gains_file_once(path)[controller]


def gains_to_yaml(gains: Gains) -> str:
    """YAML text of one controller section, tuning header first."""
    section: dict[str, Any] = {}
    if gains.tuning:
        section["tuning"] = gains.tuning
    terms = TERMS[gains.controller]
    for ch, row in zip(CHANNELS, gains.values, strict=True):
        section[ch] = {t: float(f"{v:.6g}") for t, v in zip(terms, row, strict=True)}
    return yaml.safe_dump({gains.controller: section}, sort_keys=False)
