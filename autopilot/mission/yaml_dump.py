"""Mission files (YAML, format version 1): the writer.

``dump_mission`` writes a ``Mission`` with ruamel.yaml in the layout of the shipped files
(top-level keys, ``home`` and each item on one line) and ``save_mission`` writes that to
a file whole or not at all.  Numbers are written as ``format_number`` says: the shortest text
that reads back exactly, whole numbers as integers, a dot in every other float; YAML
1.1's boolean words are quoted: so the files read the same in YAML 1.2 (ruamel.yaml, our
reader) and YAML 1.1 (PyYAML).
"""

from __future__ import annotations

import io
import math
import re
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.representer import RoundTripRepresenter

from autopilot.files import write_atomic
from autopilot.mission.model import (
    ChangeSpeed,
    Command,
    ConditionYaw,
    Delay,
    Jump,
    Land,
    LandStart,
    Lissajous,
    LoiterTurns,
    LoiterUnlimited,
    Mission,
    MissionItem,
    ReturnToLaunch,
    RoiNone,
    SetRoi,
    SplineWaypoint,
    Takeoff,
    Waypoint,
)

FORMAT_VERSION = 1


def format_number(value: float) -> str:
    """A number as YAML text that reads back exactly (and as a number in any YAML)."""
    value = float(value)
    if math.isnan(value):
        return ".nan"
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    text = repr(value)
    if "e" in text and "." not in text:  # YAML 1.1 needs a dot in a float
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


_YAML_1_1_WORDS = re.compile(r"^(?:yes|no|on|off)$", re.IGNORECASE)


class _Representer(RoundTripRepresenter):
    """ruamel.yaml's writer with numbers as ``format_number`` writes them and the words
    PyYAML (YAML 1.1) reads as booleans quoted (``yes``, ``no``, ``on``, ``off``; ruamel
    quotes ``true``, ``false`` and ``null`` itself), so both YAMLs read the same."""

    def represent_mission_float(self, value: float) -> Any:
        text = format_number(value)
        tag = "int" if re.fullmatch(r"-?[0-9]+", text) else "float"
        return self.represent_scalar(f"tag:yaml.org,2002:{tag}", text)

    def represent_mission_str(self, value: str) -> Any:
        if _YAML_1_1_WORDS.match(value):
            return self.represent_scalar("tag:yaml.org,2002:str", value, style="'")
        return self.represent_str(value)


_Representer.add_representer(float, _Representer.represent_mission_float)
_Representer.add_representer(str, _Representer.represent_mission_str)


def _flow(pairs: list[tuple[str, float | bool]]) -> CommentedMap:
    """``{key: value, ...}`` on one line."""
    out = CommentedMap(pairs)
    out.fa.set_flow_style()
    return out


def _item_pairs(item: MissionItem) -> tuple[str, list[tuple[str, float | bool]]]:
    """One item's kind and its keys (defaults left out)."""
    pairs: list[tuple[str, float | bool]] = []
    if isinstance(item, Takeoff):
        return "takeoff", [("z", item.alt_m)]
    if isinstance(item, Waypoint):
        pairs = [("x", item.north_m), ("y", item.east_m), ("z", item.alt_m)]
        if item.hold_s != 0.0:
            pairs.append(("hold_s", item.hold_s))
        if item.yaw_deg is not None:
            pairs.append(("yaw_deg", item.yaw_deg))
        if item.step:
            pairs.append(("step", True))
        return "waypoint", pairs
    if isinstance(item, Lissajous):
        pairs = [("ax_m", item.ax_m), ("ay_m", item.ay_m), ("wx_rad_s", item.wx_rad_s),
                 ("wy_rad_s", item.wy_rad_s), ("z", item.alt_m), ("duration_s", item.duration_s)]
        pairs += [(key, value) for key, value in
                  (("x0", item.x0_m), ("y0", item.y0_m), ("px_rad", item.px_rad),
                   ("py_rad", item.py_rad), ("yaw_deg", item.yaw_deg)) if value != 0.0]
        return "lissajous", pairs
    if isinstance(item, Land):
        if item.north_m is not None and item.east_m is not None:
            pairs = [("x", item.north_m), ("y", item.east_m)]
        return "land", pairs
    if isinstance(item, ReturnToLaunch):
        return "rtl", []
    if isinstance(item, Delay):
        return "delay", [("seconds", item.seconds)]
    if isinstance(item, ChangeSpeed):
        return "change_speed", [("speed_m_s", item.speed_m_s)]
    return _command_pairs(item)


def _xy(north_m: float | None, east_m: float | None) -> list[tuple[str, float | bool]]:
    return [] if north_m is None or east_m is None else [("x", north_m), ("y", east_m)]


def _command_pairs(item: MissionItem) -> tuple[str, list[tuple[str, float | bool]]]:
    """Kind and keys of the loiter, spline, yaw, ROI, jump and payload items."""
    if isinstance(item, LoiterUnlimited):
        return "loiter_unlimited", _xy(item.north_m, item.east_m) + [("z", item.alt_m)]
    if isinstance(item, LoiterTurns):
        pairs = _xy(item.north_m, item.east_m) + [("z", item.alt_m), ("turns", item.turns)]
        if item.radius_m != 0.0:
            pairs.append(("radius_m", item.radius_m))
        if not item.clockwise:
            pairs.append(("clockwise", False))
        return "loiter_turns", pairs
    if isinstance(item, SplineWaypoint):
        pairs = [("x", item.north_m), ("y", item.east_m), ("z", item.alt_m)]
        if item.hold_s != 0.0:
            pairs.append(("hold_s", item.hold_s))
        return "spline_waypoint", pairs
    if isinstance(item, ConditionYaw):
        pairs = [("angle_deg", item.angle_deg)]
        if item.rate_deg_s != 0.0:
            pairs.append(("rate_deg_s", item.rate_deg_s))
        if item.direction != 0:
            pairs.append(("direction", float(item.direction)))
        if item.relative:
            pairs.append(("relative", True))
        return "condition_yaw", pairs
    if isinstance(item, SetRoi):
        return "roi", [("x", item.north_m), ("y", item.east_m), ("z", item.alt_m)]
    if isinstance(item, RoiNone):
        return "roi_none", []
    if isinstance(item, Jump):
        return "jump", [("item", float(item.target + 1)), ("repeat", float(item.repeat))]
    if isinstance(item, LandStart):
        return "land_start", []
    if isinstance(item, Command):
        pairs = [("id", float(item.command))]
        pairs += [(f"param{k + 1}", v) for k, v in enumerate(item.params) if v != 0.0]
        return "command", pairs
    raise TypeError(f"not a mission item: {item!r}")


def dump_mission(mission: Mission) -> str:
    """The mission as version-1 YAML text; ``load_mission`` of it gives an equal Mission."""
    doc = CommentedMap([("version", FORMAT_VERSION), ("name", mission.name)])
    if mission.description:
        doc["description"] = mission.description
    doc["speed_m_s"] = float(mission.speed_m_s)
    doc["acceptance_radius_m"] = float(mission.acceptance_radius_m)
    if mission.home is not None:
        h = mission.home
        doc["home"] = _flow([("lat_deg", float(h.lat_deg)), ("lon_deg", float(h.lon_deg)),
                             ("alt_m", float(h.alt_m))])
    items = CommentedSeq()
    for item in mission.items:
        kind, pairs = _item_pairs(item)
        items.append(CommentedMap([(kind, _flow([(k, v if isinstance(v, bool) else float(v))
                                                 for k, v in pairs]))]))
    doc["items"] = items
    from autopilot.mission.yaml_fence import dump_areas  # it imports yaml_file, which needs us

    for key, value in dump_areas(mission):
        doc[key] = value
    writer = YAML(typ="rt", pure=True)
    writer.Representer = _Representer
    writer.indent(mapping=2, sequence=4, offset=2)
    writer.width = 4096  # one item, one line
    out = io.StringIO()
    writer.dump(doc, out)
    return out.getvalue()


def save_mission(path: str | Path, mission: Mission) -> None:
    """Write ``dump_mission(mission)`` to ``path``, whole or not at all."""
    write_atomic(path, dump_mission(mission))
