"""Mission files (YAML, format version 1): load and validate.

The format is documented in ``missions/README.md`` (``docs/design.md`` section 6).  Files
are read as YAML 1.2 (``yaml_text``: ``1e-3`` is a number, ``yes`` is a string, a
duplicate key is an error); ``yaml_dump`` writes them.  Each item is a mapping with one
key naming its kind; the kinds and their keys are the item registry's
(``autopilot.mission.items.registry``).  Every error is a :class:`MissionFileError`
whose message names the file, the item (counted from 1, as a reader counts the entries
of the list) and the key, for example::

    missions/bad.yaml: item 2 (waypoint): key 'zz' is not allowed (allowed: x, y, z, ...)

Mission files use the paper's axes: ``x`` north, ``y`` east, ``z`` altitude above home,
metres.  Angles are degrees (``yaw_deg``) except the Lissajous rates and phases, which
are radians as in the paper's equations 41-42.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from autopilot.mission.file_error import MissionFileError
from autopilot.mission.items import registry
from autopilot.mission.model import Home, Mission, MissionItem
from autopilot.mission.yaml_check import (
    Place,
    check_keys,
    describe,
    read_number,
    read_positive,
    read_string,
    suggest,
)
from autopilot.mission.yaml_dump import FORMAT_VERSION
from autopilot.mission.yaml_fence import parse_areas
from autopilot.mission.yaml_text import read_yaml_file

TOP_KEYS = ("version", "name", "description", "speed_m_s", "acceptance_radius_m", "home", "items",
            "fence", "rally")  # fence, rally: yaml_fence
HOME_KEYS = ("lat_deg", "lon_deg", "alt_m")


def _params(place: Place, value: Any) -> Mapping:
    """The mapping under an item's kind key (``land:`` with nothing counts as ``{}``)."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        example = registry.kind_named(place.kind).yaml_example
        raise place.fail(
            f"the value must be a mapping of keys, e.g. '{place.kind}: {example}', "
            f"got {describe(value)}"
        )
    return value


def _parse_item(source: str, number: int, entry: Any) -> MissionItem:
    place = Place(source, number)
    hint = "e.g. '- waypoint: {x: 5, y: 0, z: 5}'"
    kinds = registry.keys()
    if not isinstance(entry, dict):
        extra = ""
        if isinstance(entry, str) and entry in kinds:
            extra = f" (write '{entry}: {{}}')"
        raise place.fail(
            f"must be a mapping with exactly one key naming its kind, {hint}; "
            f"got {describe(entry)}{extra}"
        )
    if len(entry) != 1:
        keys = ", ".join(str(k) for k in entry) or "no keys"
        raise place.fail(
            f"must be a mapping with exactly one key naming its kind, {hint}; "
            f"got {len(entry)} keys ({keys})"
        )
    ((key, value),) = entry.items()
    kind = registry.kind_named(key) if isinstance(key, str) else None
    if kind is None:
        raise place.fail(
            f"unknown item kind '{key}' (known: {', '.join(kinds)})"
            f"{suggest(str(key), kinds)}",
            key=str(key),
        )
    place.kind = key
    params = _params(place, value)
    check_keys(place, params, kind.yaml_keys)
    return kind.parse(place, params)


def _parse_home(source: str, value: Any) -> Home:
    place = Place(source)
    if not isinstance(value, dict):
        raise place.fail(
            "key 'home' must be a mapping {lat_deg, lon_deg, alt_m}, "
            f"got {describe(value)}", key="home"
        )
    home = Place(source, section="home")
    check_keys(home, value, HOME_KEYS)
    lat = read_number(home, value, "lat_deg", required=True,
                      check=lambda v: -90.0 <= v <= 90.0, rule="between -90 and 90 degrees")
    lon = read_number(home, value, "lon_deg", required=True,
                      check=lambda v: -180.0 <= v <= 180.0, rule="between -180 and 180 degrees")
    alt = read_number(home, value, "alt_m", required=True)
    return Home(lat_deg=lat, lon_deg=lon, alt_m=alt)


def parse_mission(data: dict, source: str) -> Mission:
    """Validate a mission already read from YAML (``source`` names it in errors)."""
    place = Place(source)
    if not isinstance(data, dict):
        raise place.fail(
            "the top level must be a mapping with 'name' and 'items' keys, "
            f"got {describe(data)}"
        )
    check_keys(place, data, TOP_KEYS, what="top-level key")
    if "version" in data:
        version = data["version"]
        if isinstance(version, bool) or version != FORMAT_VERSION:
            raise place.fail(
                f"key 'version' must be {FORMAT_VERSION} (the only format version), "
                f"got {describe(version)}", key="version"
            )
    name = read_string(place, data, "name", required=True)
    description = read_string(place, data, "description", required=False)
    speed = read_positive(place, data, "speed_m_s", "m/s", default=1.0)
    radius = read_positive(place, data, "acceptance_radius_m", "m", default=0.2)
    home = _parse_home(source, data["home"]) if "home" in data else None
    if "items" not in data:
        raise place.fail("key 'items' is missing (it is required)", key="items")
    entries = data["items"]
    if not isinstance(entries, list):
        raise place.fail(f"key 'items' must be a list, got {describe(entries)}", key="items")
    if not entries:
        raise place.fail("key 'items' is empty: a mission needs at least one item", key="items")
    items = tuple(_parse_item(source, i + 1, entry) for i, entry in enumerate(entries))
    _check_items(source, items)
    return Mission(
        name=name, items=items, description=description, speed_m_s=speed,
        acceptance_radius_m=radius, home=home, source=source, **parse_areas(data, source),
    )


def _check_items(source: str, items: tuple[MissionItem, ...]) -> None:
    """Each item that judges itself within its mission (a jump names another item)."""
    for k, item in enumerate(items):
        kind = registry.kind_of(item)
        if kind.check is not None:
            kind.check(item, k, items, Place(source, k + 1, kind.key))


def load_mission(path: str | Path) -> Mission:
    """Read and validate a YAML mission file; raises MissionFileError."""
    source = str(path)
    data = read_yaml_file(Path(path), source)
    if data is None:
        raise MissionFileError(f"{source}: the file is empty", source=source)
    return parse_mission(data, source)
