"""Any mission file: YAML, QGroundControl ``.plan`` or ``QGC WPL 110``, into a Mission.

``load_any_mission`` reads any of the three formats (``yaml_file``, ``plan_file``,
``wpl_file``) into a Mission (with the .plan's fence and rally points).  Errors are
:class:`MissionFileError` naming the file and the item (``.plan``, counted from 1 as
QGroundControl numbers them) or the line (WPL).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from autopilot.mission.codec import mav_items_to_mission
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.file_items import read_text
from autopilot.mission.mav_frames import MissionCodecError
from autopilot.mission.model import Home, Mission
from autopilot.mission.plan_file import parse_plan_doc, plan_areas
from autopilot.mission.wpl_file import parse_wpl
from autopilot.mission.yaml_file import load_mission

YAML_SUFFIXES = (".yaml", ".yml")
PLAN_SUFFIXES = (".plan",)
WPL_SUFFIXES = (".waypoints", ".txt", ".wpl")

def _sniff(path: Path, text: str) -> str:
    suffix = path.suffix.lower()
    if suffix in YAML_SUFFIXES:
        return "yaml"
    if suffix in PLAN_SUFFIXES:
        return "plan"
    if suffix in WPL_SUFFIXES:
        return "wpl"
    stripped = text.lstrip()
    if stripped.startswith("{"):
        return "plan"
    if stripped.startswith("QGC WPL"):
        return "wpl"
    return "yaml"


def load_any_mission(path: str | Path, home: Home | None = None) -> Mission:
    """Load a YAML mission, a QGroundControl .plan or a QGC WPL file as a Mission.

    The format comes from the extension (.yaml/.yml, .plan, .waypoints/.txt/.wpl) or,
    failing that, from the content.  ``home`` overrides the file's home as the origin
    for lat/lon (.plan and WPL only; YAML files are already local).  Raises
    MissionFileError naming the file and the item or line.
    """
    p = Path(path)
    source = str(path)
    text = read_text(p)
    kind = _sniff(p, text)
    if kind == "yaml":
        return load_mission(p)
    doc: dict = {}
    if kind == "plan":
        items, file_home, doc = parse_plan_doc(text, source)
        line_of: dict[int, int] = {}
    else:
        items, file_home, line_of = parse_wpl(text, source)
    origin = home if home is not None else file_home
    try:
        mission = mav_items_to_mission(items, origin, name=p.stem)
    except MissionCodecError as exc:
        seq = exc.seq
        if kind == "plan":
            where = f"item {seq} ({exc.label})"
        else:
            where = f"line {line_of.get(seq, '?')} (seq {seq}, {exc.label})"
        raise MissionFileError(f"{source}: {where}: {exc.detail}", source=source,
                               item=seq) from None
    if not mission.items:
        raise MissionFileError(f"{source}: the mission has no items", source=source)
    label = "QGroundControl plan" if kind == "plan" else "QGC WPL file"
    fence, rally = plan_areas(doc, origin, source) if kind == "plan" else (None, ())
    return replace(mission, description=f"imported from {label} {p.name}", source=source,
                   fence=fence, rally=rally)

