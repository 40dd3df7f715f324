"""Mission files (YAML, format version 1): the writer.

``dump_mission`` writes a ``Mission`` in the layout of the shipped files (top-level
keys, ``home`` and each item on one line; each item's keys as its kind dumps them,
``autopilot.mission.items``) and ``save_mission`` writes that to a file whole or not at
all.  Numbers and words are written as ``yaml_text.dump_yaml`` says, so the files read
the same in YAML 1.2 (our reader) and YAML 1.1 (plain PyYAML).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from autopilot.files import write_atomic
from autopilot.mission.items import registry
from autopilot.mission.model import Mission
from autopilot.mission.yaml_fence import dump_areas
from autopilot.mission.yaml_text import FlowMap, dump_yaml

FORMAT_VERSION = 1


def dump_mission(mission: Mission) -> str:
    """The mission as version-1 YAML text; ``load_mission`` of it gives an equal Mission."""
    doc: dict[str, Any] = {"version": FORMAT_VERSION, "name": mission.name}
    if mission.description:
        doc["description"] = mission.description
    doc["speed_m_s"] = float(mission.speed_m_s)
    doc["acceptance_radius_m"] = float(mission.acceptance_radius_m)
    if mission.home is not None:
        h = mission.home
        doc["home"] = FlowMap([("lat_deg", float(h.lat_deg)), ("lon_deg", float(h.lon_deg)),
                               ("alt_m", float(h.alt_m))])
    items = []
    for item in mission.items:
        kind = registry.kind_of(item)
        pairs = [(k, v if isinstance(v, bool) else float(v)) for k, v in kind.dump(item)]
        items.append({kind.key: FlowMap(pairs)})
    doc["items"] = items
    for key, value in dump_areas(mission):
        doc[key] = value
    return dump_yaml(doc)


def save_mission(path: str | Path, mission: Mission) -> None:
    """Write ``dump_mission(mission)`` to ``path``, whole or not at all."""
    write_atomic(path, dump_mission(mission))
