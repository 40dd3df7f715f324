"""``lissajous``: the paper's curve x = x0 + ax cos(wx t + px), y = y0 + ay sin(wy t + py)
at altitude ``z``, flown for ``duration_s`` after a transit to its first point.

The rates and phases are radians, as in the paper's equations 41-42.  ``lissajous_curve``
turns the item into its ``autopilot.mission.lissajous.LissajousCurve``, the one curve the
navigator flies, the ground station streams and the codec samples.

MAVLink has no single item for it: encoding is an error unless the caller asks for
``lissajous='sample'``, which sends the curve as NAV_WAYPOINTs at equal path-length
steps of at most ``sample_spacing_m`` (first point = start of the curve, reached at
cruise speed, last point = its end), flown at the curve's mean speed (a DO_CHANGE_SPEED
before the samples and one restoring the cruise speed after).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.mission.items.change_speed import encode_speed
from autopilot.mission.items.kind import ItemEncoder, ItemKind, Pairs, Row, cell
from autopilot.mission.items.pilot import Pilot
from autopilot.mission.items.waypoint import CMD_NAV_WAYPOINT
from autopilot.mission.lissajous import RAMP_S, LissajousCurve
from autopilot.mission.mav_frames import MissionCodecError
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place, read_non_negative, read_number, read_positive

MAX_SAMPLED_ITEMS = 2000
"""Largest number of waypoints one sampled Lissajous may become."""


@dataclass(frozen=True)
class Lissajous(MissionItem):
    """x = x0 + ax*cos(wx*t + px), y = y0 + ay*sin(wy*t + py), altitude alt_m.

    Flown for ``duration_s`` after a transit to its first point.
    """

    ax_m: float
    ay_m: float
    wx_rad_s: float
    wy_rad_s: float
    alt_m: float
    duration_s: float
    x0_m: float = 0.0
    y0_m: float = 0.0
    px_rad: float = 0.0
    py_rad: float = 0.0
    yaw_deg: float = 0.0


def lissajous_curve(item: Lissajous, ramp_s: float = RAMP_S) -> LissajousCurve:
    """The curve of a ``Lissajous`` mission item (its ``yaw_deg`` in radians)."""
    if not isinstance(item, Lissajous):
        raise TypeError(f"not a Lissajous mission item: {item!r}")
    return LissajousCurve(item.ax_m, item.ay_m, item.wx_rad_s, item.wy_rad_s, item.alt_m,
                          item.duration_s, item.x0_m, item.y0_m, item.px_rad, item.py_rad,
                          math.radians(item.yaw_deg), ramp_s)


def lissajous_point(item: Lissajous, t_s: float) -> tuple[float, float]:
    """(north_m, east_m) of the curve ``t_s`` seconds of curve time after its start."""
    north, east, _down = lissajous_curve(item).point(t_s)
    return north, east


def sample_lissajous(item: Lissajous, spacing_m: float) -> list[tuple[float, float]]:
    """Points of the curve at equal path-length steps of at most ``spacing_m``.

    The first point is the curve's start (t = 0), the last its end (t = duration_s);
    there are ``ceil(path_length / spacing_m)`` steps between them.
    """
    if not (spacing_m > 0.0 and math.isfinite(spacing_m)):
        raise ValueError(f"sample spacing must be > 0 m, got {spacing_m}")
    t, s = _arc_table(item)
    steps = max(1, math.ceil(s[-1] / spacing_m))
    targets = np.linspace(0.0, s[-1], steps + 1)
    times = np.interp(targets, s, t)
    times[0], times[-1] = 0.0, item.duration_s
    return [lissajous_point(item, float(tk)) for tk in times]


def _arc_table(item: Lissajous, steps: int = 20000) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and path length travelled by then (m) on a fine grid."""
    t = np.linspace(0.0, item.duration_s, steps + 1)
    x, y = lissajous_curve(item).path(t)
    s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))))
    return t, s


def path_length(item: Lissajous) -> float:
    """Length (m) of the curve's horizontal path over its duration."""
    return float(_arc_table(item)[1][-1])


def parse(place: Place, p: Mapping[str, Any]) -> Lissajous:
    return Lissajous(
        ax_m=read_number(place, p, "ax_m", required=True),
        ay_m=read_number(place, p, "ay_m", required=True),
        wx_rad_s=read_number(place, p, "wx_rad_s", required=True),
        wy_rad_s=read_number(place, p, "wy_rad_s", required=True),
        alt_m=read_non_negative(place, p, "z", "m", required=True),
        duration_s=read_positive(place, p, "duration_s", "s", required=True),
        x0_m=read_number(place, p, "x0", default=0.0),
        y0_m=read_number(place, p, "y0", default=0.0),
        px_rad=read_number(place, p, "px_rad", default=0.0),
        py_rad=read_number(place, p, "py_rad", default=0.0),
        yaw_deg=read_number(place, p, "yaw_deg", default=0.0),
    )


def dump(item: Lissajous) -> Pairs:
    pairs: Pairs = [("ax_m", item.ax_m), ("ay_m", item.ay_m), ("wx_rad_s", item.wx_rad_s),
                    ("wy_rad_s", item.wy_rad_s), ("z", item.alt_m),
                    ("duration_s", item.duration_s)]
    pairs += [(key, value) for key, value in
              (("x0", item.x0_m), ("y0", item.y0_m), ("px_rad", item.px_rad),
               ("py_rad", item.py_rad), ("yaw_deg", item.yaw_deg)) if value != 0.0]
    return pairs


def encode(item: Lissajous, enc: ItemEncoder) -> None:
    if enc.lissajous != "sample":
        raise MissionCodecError(
            f"item {enc.index + 1} (lissajous) has no MAVLink mission item; "
            "call with lissajous='sample' to send it as waypoints along the curve"
        )
    spacing_m = enc.sample_spacing_m
    points = sample_lissajous(item, spacing_m)
    if len(points) > MAX_SAMPLED_ITEMS:
        raise MissionCodecError(
            f"lissajous sampled every {spacing_m} m gives {len(points)} waypoints "
            f"(limit {MAX_SAMPLED_ITEMS}); use a larger sample_spacing_m"
        )
    # Transit to the first point at cruise speed, then the curve at its mean speed.
    radius_m = enc.acceptance_radius_m
    north, east = points[0]
    enc.add(CMD_NAV_WAYPOINT, param2=radius_m, param4=item.yaw_deg,
            **enc.position(north, east, item.alt_m))
    mean_speed = path_length(item) / item.duration_s
    if mean_speed > 0.0:
        encode_speed(enc, mean_speed)
    for north, east in points[1:]:
        enc.add(CMD_NAV_WAYPOINT, param2=radius_m, param4=item.yaw_deg,
                **enc.position(north, east, item.alt_m))
    if mean_speed > 0.0:
        encode_speed(enc, enc.cruise_m_s)


def fly(item: Lissajous, pilot: Pilot) -> None:
    yaw, _ = pilot.begin()
    curve = lissajous_curve(item)
    pilot.heading_rad = curve.yaw_rad
    pilot.line(pilot.here, curve.start_ned, pilot.speed_m_s, yaw, curve.yaw_rad)
    pilot.follow(curve)


def row(item: Lissajous) -> Row:
    detail = (f"{item.ax_m:g}x{item.ay_m:g} m, w {item.wx_rad_s:.4g}/{item.wy_rad_s:.4g}"
              f", {item.duration_s:g} s (guided)")
    return "lissajous", cell(item.x0_m), cell(item.y0_m), cell(item.alt_m), detail


KIND = ItemKind(
    key="lissajous", item_type=Lissajous,
    yaml_keys=("ax_m", "ay_m", "wx_rad_s", "wy_rad_s", "z", "duration_s",
               "x0", "y0", "px_rad", "py_rad", "yaw_deg"),
    yaml_example="{ax_m: 3, ay_m: 3, wx_rad_s: 0.0785, wy_rad_s: 0.157, z: 3, duration_s: 80}",
    parse=parse, dump=dump, commands=(), encode=encode, decode=None, fly=fly, row=row,
)
