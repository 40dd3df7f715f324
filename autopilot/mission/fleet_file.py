"""Fleet files (YAML, format version 1): which mission each vehicle flies, and when.

The format is documented in ``missions/README.md`` ("Fleet files")::

    version: 1
    name: fleet_square
    vehicles:
      - {sysid: 1, mission: square.yaml}
      - {sysid: 2, mission: square.yaml, start_offset_s: 10}

``sysid`` is the vehicle's MAVLink system id (1..250, each at most once), ``mission`` a
mission file (YAML, .plan or QGC WPL 110) relative to the fleet file, ``start_offset_s``
(>= 0 s, default 0) how long after the first start this vehicle starts. Each mission is
relative to its own vehicle's home, as every mission file is. Loading reads every
mission, so a missing or broken one is refused before anything is sent. Every error is a
``MissionFileError`` naming the file, the entry (counted from 1) and the key, e.g.::

    missions/fleet.yaml: vehicle 2: key 'sysid' must be a whole number 1..250, got 0
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from autopilot.mission.file_error import MissionFileError
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.model import Mission
from autopilot.mission.yaml_check import Place, check_keys, describe, read_number, read_string
from autopilot.mission.yaml_text import read_yaml_file

FLEET_VERSION = 1
TOP_KEYS = ("version", "name", "description", "vehicles")
VEHICLE_KEYS = ("sysid", "mission", "start_offset_s")
MAX_SYSID = 250
"""The highest vehicle sysid (251-255 are ground stations' by convention)."""


@dataclass(frozen=True)
class FleetEntry:
    """One vehicle of a fleet: its sysid, mission file and start offset (s)."""

    sysid: int
    mission_path: Path
    mission: Mission
    start_offset_s: float = 0.0


@dataclass(frozen=True)
class Fleet:
    """A loaded fleet file: its entries in file order."""

    name: str
    source: str
    entries: tuple[FleetEntry, ...]

    @property
    def sysids(self) -> tuple[int, ...]:
        return tuple(e.sysid for e in self.entries)


def is_fleet_file(path: str | Path) -> bool:
    """True if ``path`` is a YAML file whose top level has a ``vehicles`` key (a fleet
    file, not a mission); False for anything else, unreadable files included."""
    p = Path(path)
    if p.suffix.lower() not in (".yaml", ".yml") or not p.is_file():
        return False
    try:
        data = read_yaml_file(p, str(path))
    except MissionFileError:
        return False
    return isinstance(data, dict) and "vehicles" in data


def load_fleet(path: str | Path) -> Fleet:
    """Load and check a fleet file and every mission it names (see module doc)."""
    p = Path(path)
    source = str(path)
    data = read_yaml_file(p, source)
    return parse_fleet(data, source=source, base=p.parent)


def parse_fleet(data: Any, *, source: str = "fleet", base: Path = Path(".")) -> Fleet:
    """A Fleet from already-parsed YAML; mission paths are relative to ``base``."""
    top = Place(source)
    if data is None:
        raise top.fail("the file is empty")
    if not isinstance(data, dict):
        raise top.fail(f"the top level must be a mapping with a 'vehicles' key, got "
                       f"{describe(data)}")
    check_keys(top, data, TOP_KEYS, "top-level key")
    if "version" in data and data["version"] != FLEET_VERSION:
        raise top.fail(f"key 'version' must be {FLEET_VERSION} (the only format version), "
                       f"got {describe(data['version'])}", key="version")
    name = read_string(top, data, "name", required=False, default=Path(source).stem)
    read_string(top, data, "description", required=False)
    vehicles = data.get("vehicles")
    if not isinstance(vehicles, list):
        raise top.fail(f"key 'vehicles' must be a list of {{sysid, mission}} entries, got "
                       f"{describe(vehicles)}", key="vehicles")
    if not vehicles:
        raise top.fail("key 'vehicles' is empty: a fleet needs at least one vehicle",
                       key="vehicles")
    entries: list[FleetEntry] = []
    first_at: dict[int, int] = {}
    for n, entry in enumerate(vehicles, start=1):
        ctx = Place(source, section=f"vehicle {n}")
        entries.append(_entry(ctx, entry, base, first_at, n))
    return Fleet(name, source, tuple(entries))


def _entry(ctx: Place, entry: Any, base: Path, first_at: dict[int, int], n: int) -> FleetEntry:
    if not isinstance(entry, dict):
        raise ctx.fail(f"must be a mapping such as '{{sysid: 1, mission: square.yaml}}', got "
                       f"{describe(entry)}")
    check_keys(ctx, entry, VEHICLE_KEYS)
    rule = f"a whole number 1..{MAX_SYSID}"
    value = read_number(ctx, entry, "sysid", required=True, rule=rule,
                    check=lambda v: v.is_integer() and 1 <= v <= MAX_SYSID)
    sysid = int(value or 0)
    if sysid in first_at:
        raise ctx.fail(f"key 'sysid': sysid {sysid} is already vehicle {first_at[sysid]} "
                       "(each vehicle at most once)", key="sysid")
    first_at[sysid] = n
    name = read_string(ctx, entry, "mission", required=True)
    offset = read_number(ctx, entry, "start_offset_s", default=0.0, rule=">= 0 s",
                     check=lambda v: v >= 0.0)
    path = Path(name) if Path(name).is_absolute() else base / name
    try:
        mission = load_any_mission(path)
    except MissionFileError as exc:
        raise ctx.fail(f"key 'mission': {exc}", key="mission") from None
    return FleetEntry(sysid, path, mission, float(offset or 0.0))
