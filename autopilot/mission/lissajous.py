"""The Lissajous curve of a mission item: one implementation for everyone who flies it.

``autopilot.mission.items.lissajous.lissajous_curve(item)`` turns a ``lissajous``
mission item into a ``LissajousCurve``.  The navigator flies it
(``autopilot.flight.reference.LissajousSegment`` puts it into reference rows), the
ground station streams it as guided position targets (``gcs.files.mission_plan``) and
the MAVLink codec samples it into waypoints (``autopilot.mission.items.lissajous``), so
all three fly the same curve.

Two clocks:

- *curve time* ``tau`` (s): the item's own parameterisation,
  ``x = x0 + ax cos(wx tau + px)``, ``y = y0 + ay sin(wy tau + py)``, ``tau`` in
  ``[0, length_s]`` (``path``, ``point``);
- *flown time* ``t`` (s since the curve began): the curve entered and left through a
  smooth time warp of ``ramp_s`` so the vehicle starts and ends it at rest; it lasts
  ``duration_s = length_s + ramp_s`` (``flown``).

Positions are NED metres relative to home (north = paper x, east = paper y, down =
-altitude), velocities m/s, accelerations m/s^2, yaw rad. Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RAMP_S = 2.0
"""Length (s) of the time warp's ramp in and out of the curve."""


def time_warp(t: np.ndarray, ramp_s: float, length_s: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Smooth warp tau(t): tau' rises from 0 to 1 over ``ramp_s`` and falls back to 0 at
    the end, for a curve of ``length_s`` (s).

    Returns tau (s), tau' (1), tau'' (1/s) at flown times ``t`` (s) and the flown
    duration ``length_s + ramp_s`` (s).
    """
    total = length_s + ramp_s
    tc = np.clip(t, 0.0, total)
    w = math.pi / ramp_s
    tau = tc - ramp_s / 2.0
    td = np.ones_like(tc)
    tdd = np.zeros_like(tc)
    a = tc < ramp_s
    ta = tc[a]
    tau[a] = 0.5 * (ta - np.sin(w * ta) / w)
    td[a] = 0.5 * (1.0 - np.cos(w * ta))
    tdd[a] = 0.5 * w * np.sin(w * ta)
    e = tc > total - ramp_s
    tr = total - tc[e]
    tau[e] = length_s - 0.5 * (tr - np.sin(w * tr) / w)
    td[e] = 0.5 * (1.0 - np.cos(w * tr))
    tdd[e] = -0.5 * w * np.sin(w * tr)
    after = t >= total
    td[after] = 0.0
    tdd[after] = 0.0
    return tau, td, tdd, total


@dataclass(frozen=True)
class LissajousCurve:
    """x = x0 + ax cos(wx tau + px), y = y0 + ay sin(wy tau + py), altitude ``alt_m``.

    Metres, rad/s, rad; ``length_s`` of curve time, flown in ``duration_s`` (see module
    doc); the heading is held at ``yaw_rad``.
    """

    ax_m: float
    ay_m: float
    wx_rad_s: float
    wy_rad_s: float
    alt_m: float
    length_s: float
    x0_m: float = 0.0
    y0_m: float = 0.0
    px_rad: float = 0.0
    py_rad: float = 0.0
    yaw_rad: float = 0.0
    ramp_s: float = RAMP_S

    @property
    def duration_s(self) -> float:
        """Flown duration (s): the curve plus the warp's ramps."""
        return self.length_s + self.ramp_s

    def path(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(north_m, east_m) arrays at curve times ``tau`` (s)."""
        tau = np.asarray(tau, dtype=float)
        return (self.x0_m + self.ax_m * np.cos(self.wx_rad_s * tau + self.px_rad),
                self.y0_m + self.ay_m * np.sin(self.wy_rad_s * tau + self.py_rad))

    def point(self, tau: float) -> tuple[float, float, float]:
        """NED position (m) at curve time ``tau`` (s)."""
        return (self.x0_m + self.ax_m * math.cos(self.wx_rad_s * tau + self.px_rad),
                self.y0_m + self.ay_m * math.sin(self.wy_rad_s * tau + self.py_rad),
                -self.alt_m)

    @property
    def start_ned(self) -> tuple[float, float, float]:
        """Where the curve begins (m NED), at rest."""
        return self.point(0.0)

    @property
    def end_ned(self) -> tuple[float, float, float]:
        """Where the curve ends (m NED), at rest."""
        return self.point(self.length_s)

    def flown(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m), velocity (m/s) and acceleration (m/s^2) NED, each (len(t), 3),
        at flown times ``t`` (s since the curve began; held at the end after
        ``duration_s``)."""
        t = np.asarray(t, dtype=float)
        tau, td, tdd, _ = time_warp(t, self.ramp_s, self.length_s)
        ax, ay, wx, wy = self.ax_m, self.ay_m, self.wx_rad_s, self.wy_rad_s
        px = wx * tau + self.px_rad
        py = wy * tau + self.py_rad
        n = len(t)
        pos = np.zeros((n, 3))
        vel = np.zeros((n, 3))
        acc = np.zeros((n, 3))
        pos[:, 0] = self.x0_m + ax * np.cos(px)
        pos[:, 1] = self.y0_m + ay * np.sin(py)
        pos[:, 2] = -self.alt_m
        vx_tau = -ax * wx * np.sin(px)
        vy_tau = ay * wy * np.cos(py)
        vel[:, 0] = vx_tau * td
        vel[:, 1] = vy_tau * td
        acc[:, 0] = -ax * wx * wx * np.cos(px) * td * td + vx_tau * tdd
        acc[:, 1] = -ay * wy * wy * np.sin(py) * td * td + vy_tau * tdd
        return pos, vel, acc
