"""Time-parameterised reference segments: position, velocity, acceleration and yaw.

Every segment maps time since its start ``t`` (s, array) to reference rows laid out as
``autopilot.control.layout`` says (NED metres, m/s, m/s^2, yaw rad, yaw rate rad/s).
Waypoint legs follow a smooth speed profile: cosine ramps to the cruise speed and back,
so velocity and acceleration are continuous.  The paper's raw step setpoints are the
``StepSegment``.  Lissajous trajectories are a mission item's curve
(``autopilot.mission.lissajous``: analytic, entered and left through a smooth time warp
so the vehicle starts and ends them at rest).  Loiter turns are ``CircleSegment`` (the
same cosine profile along the arc, nose to the centre), spline waypoints
``SplineSegment`` (a cubic Hermite curve in time between given end velocities) and
CONDITION_YAW turns ``YawSegment`` (a heading profile on the spot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from autopilot.control.layout import R_ACC, R_POS, R_VEL, R_YAW, R_YAW_RATE, REF_SIZE
from autopilot.mission.items.lissajous import Lissajous, lissajous_curve
from autopilot.mission.lissajous import LissajousCurve

MAX_ACCEL_M_S2 = 1.0
LAND_BELOW_GROUND_M = 1.0


def _rows(n: int) -> np.ndarray:
    return np.zeros((n, REF_SIZE))


def profile(t: np.ndarray, distance_m: float, speed_m_s: float, accel_m_s2: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Distance, speed and acceleration along a rest-to-rest leg; and its duration (s).

    Cosine ramps of length ``Ta = pi*v/(2*a_max)``; a leg shorter than ``v*Ta`` lowers
    its peak speed so the ramps still fit.
    """
    if distance_m <= 1e-9:
        z = np.zeros_like(t)
        return z, z.copy(), z.copy(), 0.0
    v = speed_m_s
    ta = math.pi * v / (2.0 * accel_m_s2)
    if distance_m < v * ta:
        # Peak speed v with ramps ta = pi v / (2a) covering distance v*ta = d.
        v = math.sqrt(2.0 * accel_m_s2 * distance_m / math.pi)
        ta = distance_m / v
    total = distance_m / v + ta
    tc = np.clip(t, 0.0, total)
    s = np.empty_like(tc)
    sd = np.empty_like(tc)
    sdd = np.empty_like(tc)
    w = math.pi / ta
    acc = tc < ta
    dec = tc > total - ta
    cru = ~(acc | dec)
    ta_ = tc[acc]
    s[acc] = 0.5 * v * (ta_ - np.sin(w * ta_) / w)
    sd[acc] = 0.5 * v * (1.0 - np.cos(w * ta_))
    sdd[acc] = 0.5 * v * w * np.sin(w * ta_)
    tr = total - tc[dec]
    s[dec] = distance_m - 0.5 * v * (tr - np.sin(w * tr) / w)
    sd[dec] = 0.5 * v * (1.0 - np.cos(w * tr))
    sdd[dec] = -0.5 * v * w * np.sin(w * tr)
    s[cru] = 0.5 * v * ta + v * (tc[cru] - ta)
    sd[cru] = v
    sdd[cru] = 0.0
    after = t >= total
    sd[after] = 0.0
    sdd[after] = 0.0
    return s, sd, sdd, total


@dataclass(frozen=True)
class HoldSegment:
    """Hold a position and heading indefinitely."""

    pos_ned: tuple[float, float, float]
    yaw_rad: float = 0.0
    duration_s: float = math.inf

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference rows (len(t), 13)."""
        r = _rows(len(t))
        r[:, R_POS:R_POS + 3] = self.pos_ned
        r[:, R_YAW] = self.yaw_rad
        return r

    @property
    def end_ned(self) -> tuple[float, float, float]:
        return self.pos_ned


@dataclass(frozen=True)
class StepSegment(HoldSegment):
    """The paper's raw step setpoint: the target at once (duration 0, then held)."""

    duration_s: float = 0.0


@dataclass(frozen=True)
class LineSegment:
    """Straight rest-to-rest leg at a cruise speed, yaw blended along the same profile."""

    start_ned: tuple[float, float, float]
    end_ned: tuple[float, float, float]
    speed_m_s: float
    yaw_start_rad: float = 0.0
    yaw_end_rad: float = 0.0
    accel_m_s2: float = MAX_ACCEL_M_S2

    @cached_property
    def duration_s(self) -> float:
        """Leg duration (s), computed once: the real-time loop asks for it every chunk."""
        d = math.dist(self.start_ned, self.end_ned)
        return profile(np.zeros(1), d, self.speed_m_s, self.accel_m_s2)[3]

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference rows (len(t), 13)."""
        a = np.asarray(self.start_ned)
        b = np.asarray(self.end_ned)
        d = float(np.linalg.norm(b - a))
        s, sd, sdd, total = profile(t, d, self.speed_m_s, self.accel_m_s2)
        unit = (b - a) / d if d > 1e-9 else np.zeros(3)
        r = _rows(len(t))
        r[:, R_POS:R_POS + 3] = a + np.outer(s, unit)
        r[:, R_VEL:R_VEL + 3] = np.outer(sd, unit)
        r[:, R_ACC:R_ACC + 3] = np.outer(sdd, unit)
        dyaw = (self.yaw_end_rad - self.yaw_start_rad + math.pi) % (2 * math.pi) - math.pi
        if d > 1e-9:
            r[:, R_YAW] = self.yaw_start_rad + dyaw * s / d
            r[:, R_YAW_RATE] = dyaw * sd / d
        else:
            r[:, R_YAW] = self.yaw_end_rad
        return r


@dataclass(frozen=True)
class LissajousSegment:
    """A mission item's Lissajous curve (``autopilot.mission.lissajous``) as reference rows."""

    curve: LissajousCurve

    @classmethod
    def from_item(cls, item: Lissajous) -> LissajousSegment:
        """The segment of a ``Lissajous`` mission item."""
        return cls(lissajous_curve(item))

    @property
    def duration_s(self) -> float:
        return self.curve.duration_s

    @property
    def yaw_rad(self) -> float:
        return self.curve.yaw_rad

    @property
    def start_ned(self) -> tuple[float, float, float]:
        return self.curve.start_ned

    @property
    def end_ned(self) -> tuple[float, float, float]:
        return self.curve.end_ned

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference rows (len(t), 13)."""
        pos, vel, acc = self.curve.flown(t)
        r = _rows(len(t))
        r[:, R_POS:R_POS + 3] = pos
        r[:, R_VEL:R_VEL + 3] = vel
        r[:, R_ACC:R_ACC + 3] = acc
        r[:, R_YAW] = self.curve.yaw_rad
        return r


@dataclass(frozen=True)
class LandSegment:
    """Descend at ``descent_m_s`` from ``start_ned`` (ramped in), on through the ground.

    The reference keeps descending to ``LAND_BELOW_GROUND_M`` below the ground so thrust
    drops after touchdown and the landing detector can see it.
    """

    start_ned: tuple[float, float, float]
    descent_m_s: float = 0.5
    yaw_rad: float = 0.0
    accel_m_s2: float = 0.5

    @property
    def duration_s(self) -> float:
        return math.inf

    @property
    def end_ned(self) -> tuple[float, float, float]:
        return (self.start_ned[0], self.start_ned[1], LAND_BELOW_GROUND_M)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference rows (len(t), 13)."""
        d = max(LAND_BELOW_GROUND_M - self.start_ned[2], 0.0)
        s, sd, sdd, _ = profile(np.asarray(t, dtype=float), d + 1e-6, self.descent_m_s,
                                self.accel_m_s2)
        r = _rows(len(t))
        r[:, 0] = self.start_ned[0]
        r[:, 1] = self.start_ned[1]
        r[:, 2] = self.start_ned[2] + s
        r[:, 5] = sd
        r[:, 8] = sdd
        r[:, R_YAW] = self.yaw_rad
        return r


@dataclass(frozen=True)
class CircleSegment:
    """``angle_rad`` of arc about ``centre_ned`` at ``radius_m`` (positive: clockwise seen
    from above, i.e. north towards east), starting at bearing ``start_rad`` from the
    centre, rest to rest along the cosine speed profile at ``speed_m_s``; the nose points
    at the centre (as ArduCopter's circle)."""

    centre_ned: tuple[float, float, float]
    radius_m: float
    start_rad: float
    angle_rad: float
    speed_m_s: float
    accel_m_s2: float = MAX_ACCEL_M_S2

    @cached_property
    def duration_s(self) -> float:
        return profile(np.zeros(1), abs(self.angle_rad) * self.radius_m, self.speed_m_s,
                       self.accel_m_s2)[3]

    def _theta(self, s: np.ndarray) -> np.ndarray:
        return self.start_rad + math.copysign(1.0, self.angle_rad) * s / self.radius_m

    @property
    def end_ned(self) -> tuple[float, float, float]:
        th = self.start_rad + self.angle_rad
        c = self.centre_ned
        return (c[0] + self.radius_m * math.cos(th), c[1] + self.radius_m * math.sin(th), c[2])

    @property
    def end_yaw_rad(self) -> float:
        return self.start_rad + self.angle_rad + math.pi

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference rows (len(t), 13)."""
        r0 = self.radius_m
        s, sd, sdd, _ = profile(np.asarray(t, dtype=float), abs(self.angle_rad) * r0,
                                self.speed_m_s, self.accel_m_s2)
        sign = math.copysign(1.0, self.angle_rad)
        th = self._theta(s)
        c, sn = np.cos(th), np.sin(th)
        r = _rows(len(t))
        r[:, 0] = self.centre_ned[0] + r0 * c
        r[:, 1] = self.centre_ned[1] + r0 * sn
        r[:, 2] = self.centre_ned[2]
        r[:, 3] = -sign * sd * sn
        r[:, 4] = sign * sd * c
        r[:, 6] = -sign * sdd * sn - sd**2 / r0 * c
        r[:, 7] = sign * sdd * c - sd**2 / r0 * sn
        r[:, R_YAW] = th + math.pi
        r[:, R_YAW_RATE] = sign * sd / r0
        return r


@dataclass(frozen=True)
class SplineSegment:
    """A cubic Hermite curve in time from ``start_ned`` to ``end_ned`` with the end
    velocities ``vel_start`` / ``vel_end`` (NED m/s) over ``duration_s``; past its end it
    goes on at ``vel_end`` (so a fly-through joins the next segment without a kink).
    Heading blends from ``yaw_start_rad`` to ``yaw_end_rad`` (smoothstep)."""

    start_ned: tuple[float, float, float]
    end_ned: tuple[float, float, float]
    vel_start: tuple[float, float, float]
    vel_end: tuple[float, float, float]
    duration_s: float
    yaw_start_rad: float = 0.0
    yaw_end_rad: float = 0.0

    @classmethod
    def through(cls, start: tuple[float, float, float], end: tuple[float, float, float],
                vel_start: tuple[float, float, float], vel_end: tuple[float, float, float],
                speed_m_s: float, yaw_start: float, yaw_end: float,
                accel_m_s2: float = MAX_ACCEL_M_S2) -> SplineSegment:
        """The segment timed so that its mean speed is about ``speed_m_s`` (slower where
        it starts or ends at rest, and so that a rest-to-rest curve peaks at
        ``accel_m_s2``)."""
        chord = math.dist(start, end)
        rests = sum(1 for v in (vel_start, vel_end) if math.hypot(*v) < 1e-9)
        factor = 1.0 + 0.25 * rests
        T = max(chord / speed_m_s * factor, 1e-3)
        for _ in range(3):  # length of the curve itself, with the ends' velocities
            seg = cls(start, end, vel_start, vel_end, T, yaw_start, yaw_end)
            length = seg.length_m()
            T = max(length / speed_m_s * factor, math.sqrt(6.0 * chord / accel_m_s2), 1e-3)
        return cls(start, end, vel_start, vel_end, T, yaw_start, yaw_end)

    def length_m(self, n: int = 200) -> float:
        """Length (m) of the curve."""
        p = self.sample(np.linspace(0.0, self.duration_s, n + 1))[:, 0:3]
        return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference rows (len(t), 13)."""
        t = np.asarray(t, dtype=float)
        T = self.duration_s
        u = np.clip(t / T, 0.0, 1.0)[:, None]
        p0, p1 = np.asarray(self.start_ned), np.asarray(self.end_ned)
        m0, m1 = np.asarray(self.vel_start) * T, np.asarray(self.vel_end) * T
        u2, u3 = u * u, u * u * u
        pos = (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 \
            + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1
        vel = ((6 * u2 - 6 * u) * p0 + (3 * u2 - 4 * u + 1) * m0
               + (-6 * u2 + 6 * u) * p1 + (3 * u2 - 2 * u) * m1) / T
        acc = ((12 * u - 6) * p0 + (6 * u - 4) * m0 + (-12 * u + 6) * p1
               + (6 * u - 2) * m1) / T**2
        after = (t > T)[:, None]
        over = np.maximum(t - T, 0.0)[:, None]
        pos = np.where(after, p1 + over * np.asarray(self.vel_end), pos)
        vel = np.where(after, np.asarray(self.vel_end), vel)
        acc = np.where(after, 0.0, acc)
        r = _rows(len(t))
        r[:, R_POS:R_POS + 3] = pos
        r[:, R_VEL:R_VEL + 3] = vel
        r[:, R_ACC:R_ACC + 3] = acc
        dyaw = (self.yaw_end_rad - self.yaw_start_rad + math.pi) % (2 * math.pi) - math.pi
        w = u[:, 0]
        r[:, R_YAW] = self.yaw_start_rad + dyaw * (3 * w**2 - 2 * w**3)
        r[:, R_YAW_RATE] = np.where(t > T, 0.0, dyaw * (6 * w - 6 * w**2) / T)
        return r


@dataclass(frozen=True)
class YawSegment:
    """Hold a position and turn the heading by ``turn_rad`` (signed: positive clockwise)
    from ``yaw_start_rad`` at up to ``rate_rad_s``, rest to rest (cosine profile)."""

    pos_ned: tuple[float, float, float]
    yaw_start_rad: float
    turn_rad: float
    rate_rad_s: float

    @property
    def accel_rad_s2(self) -> float:
        return 2.0 * self.rate_rad_s

    @cached_property
    def duration_s(self) -> float:
        return profile(np.zeros(1), abs(self.turn_rad), self.rate_rad_s, self.accel_rad_s2)[3]

    @property
    def end_ned(self) -> tuple[float, float, float]:
        return self.pos_ned

    @property
    def end_yaw_rad(self) -> float:
        return self.yaw_start_rad + self.turn_rad

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Reference rows (len(t), 13)."""
        s, sd, _, _ = profile(np.asarray(t, dtype=float), abs(self.turn_rad), self.rate_rad_s,
                              self.accel_rad_s2)
        sign = math.copysign(1.0, self.turn_rad)
        r = _rows(len(t))
        r[:, R_POS:R_POS + 3] = self.pos_ned
        r[:, R_YAW] = self.yaw_start_rad + sign * s
        r[:, R_YAW_RATE] = sign * sd
        return r


Segment = (HoldSegment | StepSegment | LineSegment | LissajousSegment | LandSegment
           | CircleSegment | SplineSegment | YawSegment)
