"""Mission files (YAML, format version 1): load, validate, dump.

The format is documented in ``missions/README.md`` (``docs/design.md`` section 6).  Files
are read as YAML 1.2 with ruamel.yaml (``1e-3`` is a number, ``yes`` is a string, a
duplicate key is an error); ``dump_mission`` and ``save_mission`` (``yaml_dump``) write
them.  Every error is a :class:`MissionFileError` whose message names the file, the
item (counted from 1, as a reader counts the entries of the list) and the key, for
example::

    missions/bad.yaml: item 2 (waypoint): key 'zz' is not allowed (allowed: x, y, z, ...)

Mission files use the paper's axes: ``x`` north, ``y`` east, ``z`` altitude above home,
metres.  Angles are degrees (``yaw_deg``) except the Lissajous rates and phases, which
are radians as in the paper's equations 41-42.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.constructor import DuplicateKeyError
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.nodes import MappingNode, ScalarNode, SequenceNode

from autopilot.mission.model import (
    ChangeSpeed,
    Command,
    ConditionYaw,
    Delay,
    Home,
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
from autopilot.mission.wire import PAYLOAD_COMMANDS
from autopilot.mission.yaml_dump import FORMAT_VERSION, dump_mission, format_number, save_mission

__all__ = ["FORMAT_VERSION", "ITEM_KEYS", "MissionFileError", "dump_mission", "load_mission",
           "parse_mission", "save_mission"]

TOP_KEYS = ("version", "name", "description", "speed_m_s", "acceptance_radius_m", "home", "items",
            "fence", "rally")  # fence, rally: yaml_fence
HOME_KEYS = ("lat_deg", "lon_deg", "alt_m")
ITEM_KEYS: dict[str, tuple[str, ...]] = {
    "takeoff": ("z",),
    "waypoint": ("x", "y", "z", "hold_s", "yaw_deg", "step"),
    "lissajous": (
        "ax_m", "ay_m", "wx_rad_s", "wy_rad_s", "z", "duration_s",
        "x0", "y0", "px_rad", "py_rad", "yaw_deg",
    ),
    "land": ("x", "y"),
    "rtl": (),
    "delay": ("seconds",),
    "change_speed": ("speed_m_s",),
    "loiter_unlimited": ("x", "y", "z"),
    "loiter_turns": ("x", "y", "z", "turns", "radius_m", "clockwise"),
    "spline_waypoint": ("x", "y", "z", "hold_s"),
    "condition_yaw": ("angle_deg", "rate_deg_s", "direction", "relative"),
    "roi": ("x", "y", "z"),
    "roi_none": (),
    "jump": ("item", "repeat"),
    "land_start": (),
    "command": ("id", "param1", "param2", "param3", "param4", "param5", "param6", "param7"),
}
"""Allowed keys of each item kind, in documentation order."""


class MissionFileError(ValueError):
    """A mission file (or mission dict) that cannot be used.

    ``source`` is the file name, ``item`` the 1-based item number (or None for the top
    level), ``key`` the offending key (or None).
    """

    def __init__(
        self, message: str, *, source: str = "", item: int | None = None, key: str | None = None
    ) -> None:
        super().__init__(message)
        self.source = source
        self.item = item
        self.key = key


# --------------------------------------------------------------------------- YAML reading


def _yaml() -> YAML:
    """ruamel.yaml's safe reader, pure Python (errors read the same with or without its
    C extension)."""
    return YAML(typ="safe", pure=True)


def _read_yaml(path: Path, source: str) -> Any:
    """Read and parse a YAML 1.2 file; every failure becomes a MissionFileError."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MissionFileError(f"{source}: file not found", source=source) from None
    except IsADirectoryError:
        raise MissionFileError(f"{source}: is a directory, not a file", source=source) from None
    except UnicodeDecodeError as exc:
        raise MissionFileError(
            f"{source}: not UTF-8 text (byte {exc.start})", source=source
        ) from None
    except OSError as exc:
        raise MissionFileError(f"{source}: cannot read: {exc.strerror}", source=source) from None
    try:
        return _yaml().load(text)
    except DuplicateKeyError as exc:
        raise _invalid(source, exc.problem_mark, _duplicate(text, exc)) from None
    except MarkedYAMLError as exc:
        what = exc.problem or exc.context or "syntax error"
        raise _invalid(source, exc.problem_mark or exc.context_mark, what) from None
    except YAMLError as exc:  # e.g. a control character (ruamel's ReaderError)
        at = getattr(exc, "position", None)
        where = "" if at is None else f" at character {at + 1}"
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MissionFileError(f"{source}: invalid YAML{where}: {first}", source=source) \
            from None
    except RecursionError:
        raise MissionFileError(f"{source}: invalid YAML: nested too deeply",
                               source=source) from None


def _invalid(source: str, mark: Any, what: str) -> MissionFileError:
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    return MissionFileError(f"{source}: invalid YAML{where}: {what}", source=source)


def _duplicate(text: str, exc: DuplicateKeyError) -> str:
    """'duplicate key 'x' (first at line N)' for the key at ``exc.problem_mark``."""
    mark = exc.problem_mark
    stack = [_yaml().compose(text)]
    while stack:
        node = stack.pop()
        if isinstance(node, MappingNode):
            first: dict[tuple[str, str], int] = {}
            for key, value in node.value:
                stack.extend((key, value))
                if not isinstance(key, ScalarNode):
                    continue
                ident = (key.tag, key.value)
                at = (key.start_mark.line, key.start_mark.column)
                if ident in first and mark is not None and at == (mark.line, mark.column):
                    return f"duplicate key {key.value!r} (first at line {first[ident] + 1})"
                first.setdefault(ident, key.start_mark.line)
        elif isinstance(node, SequenceNode):
            stack.extend(node.value)
    return str(exc.problem or "duplicate key")


# --------------------------------------------------------------------------- validation


def _describe(value: Any) -> str:
    """Short human description of a YAML value, for error messages."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"boolean {'true' if value else 'false'}"
    if isinstance(value, (int, float)):
        return f"number {format_number(value)}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"string {shown!r}"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


def _suggest(word: str, choices: tuple[str, ...] | list[str]) -> str:
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


class _Ctx:
    """Where we are in the document: builds messages and raises errors."""

    def __init__(
        self,
        source: str,
        item: int | None = None,
        kind: str | None = None,
        section: str | None = None,
    ) -> None:
        self.source = source
        self.item = item
        self.kind = kind
        self.section = section

    def where(self) -> str:
        if self.section is not None:
            return f"{self.source}: {self.section}:"
        if self.item is None:
            return f"{self.source}:"
        if self.kind is None:
            return f"{self.source}: item {self.item}:"
        return f"{self.source}: item {self.item} ({self.kind}):"

    def fail(self, text: str, key: str | None = None) -> MissionFileError:
        return MissionFileError(
            f"{self.where()} {text}", source=self.source, item=self.item, key=key
        )


def _check_keys(ctx: _Ctx, data: Mapping, allowed: tuple[str, ...], what: str = "key") -> None:
    for key in data:
        if not isinstance(key, str):
            raise ctx.fail(f"{what} {key!r} is not a name (keys must be strings)", key=str(key))
        if key not in allowed:
            listed = ", ".join(allowed) if allowed else "none"
            raise ctx.fail(
                f"{what} '{key}' is not allowed (allowed: {listed}){_suggest(key, allowed)}",
                key=key,
            )


def _number(
    ctx: _Ctx,
    data: Mapping,
    key: str,
    *,
    default: float | None = None,
    required: bool = False,
    check: Callable[[float], bool] | None = None,
    rule: str = "",
) -> float | None:
    """Read a finite number; ``check``/``rule`` state a range such as '> 0 m/s'."""
    if key not in data:
        if required:
            raise ctx.fail(f"key '{key}' is missing (it is required)", key=key)
        return default
    value = data[key]
    if value is None:
        raise ctx.fail(f"key '{key}' has no value (expected a number)", key=key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.fail(f"key '{key}' must be a number, got {_describe(value)}", key=key)
    number = float(value)
    if not math.isfinite(number):
        raise ctx.fail(f"key '{key}' must be a finite number, got {format_number(number)}", key=key)
    if check is not None and not check(number):
        raise ctx.fail(f"key '{key}' must be {rule}, got {format_number(number)}", key=key)
    return number


def _positive(ctx: _Ctx, data: Mapping, key: str, unit: str, **kw: Any) -> float | None:
    return _number(ctx, data, key, check=lambda v: v > 0.0, rule=f"> 0 {unit}".rstrip(), **kw)


def _non_negative(ctx: _Ctx, data: Mapping, key: str, unit: str, **kw: Any) -> float | None:
    return _number(ctx, data, key, check=lambda v: v >= 0.0, rule=f">= 0 {unit}".rstrip(), **kw)


def _bool(ctx: _Ctx, data: Mapping, key: str, default: bool) -> bool:
    if key not in data:
        return default
    value = data[key]
    if not isinstance(value, bool):
        raise ctx.fail(f"key '{key}' must be true or false, got {_describe(value)}", key=key)
    return value


def _whole(ctx: _Ctx, data: Mapping, key: str, *, required: bool = False, default: int = 0,
           minimum: int | None = None) -> int:
    """Read a whole number (``3`` or ``3.0``), optionally >= ``minimum``."""
    rule = "a whole number" + ("" if minimum is None else f" >= {minimum}")
    value = _number(ctx, data, key, required=required, default=float(default),
                    check=lambda v: v.is_integer() and (minimum is None or v >= minimum),
                    rule=rule)
    return int(value)


def _string(ctx: _Ctx, data: Mapping, key: str, *, required: bool, default: str = "") -> str:
    if key not in data:
        if required:
            raise ctx.fail(f"key '{key}' is missing (it is required)", key=key)
        return default
    value = data[key]
    if not isinstance(value, str):
        raise ctx.fail(f"key '{key}' must be a string, got {_describe(value)}", key=key)
    if required and not value.strip():
        raise ctx.fail(f"key '{key}' must not be empty", key=key)
    return value


def _params(ctx: _Ctx, value: Any) -> Mapping:
    """The mapping under an item's kind key (``land:`` with nothing counts as ``{}``)."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ctx.fail(
            f"the value must be a mapping of keys, e.g. '{ctx.kind}: {_EXAMPLES[ctx.kind]}', "
            f"got {_describe(value)}"
        )
    return value


_EXAMPLES = {
    "takeoff": "{z: 5}",
    "waypoint": "{x: 5, y: 0, z: 5}",
    "lissajous": "{ax_m: 3, ay_m: 3, wx_rad_s: 0.0785, wy_rad_s: 0.157, z: 3, duration_s: 80}",
    "land": "{}",
    "rtl": "{}",
    "delay": "{seconds: 2}",
    "change_speed": "{speed_m_s: 2}",
    "loiter_unlimited": "{x: 5, y: 0, z: 5}",
    "loiter_turns": "{x: 5, y: 0, z: 5, turns: 2, radius_m: 3}",
    "spline_waypoint": "{x: 5, y: 0, z: 5}",
    "condition_yaw": "{angle_deg: 90}",
    "roi": "{x: 10, y: 0, z: 0}",
    "roi_none": "{}",
    "jump": "{item: 2, repeat: 3}",
    "land_start": "{}",
    "command": "{id: 206, param1: 25}",
}


def _parse_takeoff(ctx: _Ctx, p: Mapping) -> Takeoff:
    return Takeoff(alt_m=_positive(ctx, p, "z", "m", required=True))


def _parse_waypoint(ctx: _Ctx, p: Mapping) -> Waypoint:
    return Waypoint(
        north_m=_number(ctx, p, "x", required=True),
        east_m=_number(ctx, p, "y", required=True),
        alt_m=_non_negative(ctx, p, "z", "m", required=True),
        hold_s=_non_negative(ctx, p, "hold_s", "s", default=0.0),
        yaw_deg=_number(ctx, p, "yaw_deg", default=None),
        step=_bool(ctx, p, "step", False),
    )


def _parse_lissajous(ctx: _Ctx, p: Mapping) -> Lissajous:
    return Lissajous(
        ax_m=_number(ctx, p, "ax_m", required=True),
        ay_m=_number(ctx, p, "ay_m", required=True),
        wx_rad_s=_number(ctx, p, "wx_rad_s", required=True),
        wy_rad_s=_number(ctx, p, "wy_rad_s", required=True),
        alt_m=_non_negative(ctx, p, "z", "m", required=True),
        duration_s=_positive(ctx, p, "duration_s", "s", required=True),
        x0_m=_number(ctx, p, "x0", default=0.0),
        y0_m=_number(ctx, p, "y0", default=0.0),
        px_rad=_number(ctx, p, "px_rad", default=0.0),
        py_rad=_number(ctx, p, "py_rad", default=0.0),
        yaw_deg=_number(ctx, p, "yaw_deg", default=0.0),
    )


def _parse_land(ctx: _Ctx, p: Mapping) -> Land:
    if ("x" in p) != ("y" in p):
        missing = "y" if "x" in p else "x"
        raise ctx.fail(
            f"key '{missing}' is missing (give both x and y to land at a point, "
            "or neither to land where the vehicle is)",
            key=missing,
        )
    return Land(north_m=_number(ctx, p, "x"), east_m=_number(ctx, p, "y"))


def _optional_xy(ctx: _Ctx, p: Mapping, what: str) -> tuple[float | None, float | None]:
    """x and y, both or neither (neither: where the plan stands)."""
    if ("x" in p) != ("y" in p):
        missing = "y" if "x" in p else "x"
        raise ctx.fail(f"key '{missing}' is missing (give both x and y {what}, or neither "
                       "for where the vehicle is)", key=missing)
    return _number(ctx, p, "x"), _number(ctx, p, "y")


def _parse_loiter_unlimited(ctx: _Ctx, p: Mapping) -> LoiterUnlimited:
    north, east = _optional_xy(ctx, p, "to loiter at a point")
    return LoiterUnlimited(north_m=north, east_m=east,
                           alt_m=_non_negative(ctx, p, "z", "m", required=True))


def _parse_loiter_turns(ctx: _Ctx, p: Mapping) -> LoiterTurns:
    north, east = _optional_xy(ctx, p, "for the centre")
    return LoiterTurns(
        north_m=north, east_m=east, alt_m=_non_negative(ctx, p, "z", "m", required=True),
        turns=_positive(ctx, p, "turns", "", required=True),
        radius_m=_non_negative(ctx, p, "radius_m", "m", default=0.0),
        clockwise=_bool(ctx, p, "clockwise", True),
    )


def _parse_spline_waypoint(ctx: _Ctx, p: Mapping) -> SplineWaypoint:
    return SplineWaypoint(
        north_m=_number(ctx, p, "x", required=True),
        east_m=_number(ctx, p, "y", required=True),
        alt_m=_non_negative(ctx, p, "z", "m", required=True),
        hold_s=_non_negative(ctx, p, "hold_s", "s", default=0.0),
    )


def _parse_condition_yaw(ctx: _Ctx, p: Mapping) -> ConditionYaw:
    direction = _number(ctx, p, "direction", default=0.0, check=lambda v: v in (-1, 0, 1),
                        rule="-1 (counter-clockwise), 0 (shortest) or 1 (clockwise)")
    return ConditionYaw(
        angle_deg=_number(ctx, p, "angle_deg", required=True),
        rate_deg_s=_non_negative(ctx, p, "rate_deg_s", "deg/s", default=0.0),
        direction=int(direction), relative=_bool(ctx, p, "relative", False),
    )


def _parse_roi(ctx: _Ctx, p: Mapping) -> SetRoi:
    return SetRoi(north_m=_number(ctx, p, "x", required=True),
                  east_m=_number(ctx, p, "y", required=True),
                  alt_m=_number(ctx, p, "z", default=0.0))


def _parse_jump(ctx: _Ctx, p: Mapping) -> Jump:
    item = _whole(ctx, p, "item", required=True, minimum=1)
    return Jump(target=item - 1, repeat=_whole(ctx, p, "repeat", required=True, minimum=-1))


def _parse_command(ctx: _Ctx, p: Mapping) -> Command:
    known = ", ".join(str(c) for c in sorted(PAYLOAD_COMMANDS))
    cmd = _whole(ctx, p, "id", required=True, minimum=0)
    if cmd not in PAYLOAD_COMMANDS:
        raise ctx.fail(f"key 'id': command {cmd} is not a payload command this vehicle "
                       f"passes (known: {known})", key="id")
    params = tuple(_command_param(ctx, p, f"param{k}") for k in range(1, 8))
    return Command(command=cmd, params=params)


def _command_param(ctx: _Ctx, p: Mapping, key: str) -> float:
    """A payload command's parameter: a number, or .nan (MAVLink's "unset")."""
    value = p.get(key, 0.0)
    if isinstance(value, float) and math.isnan(value):
        return value
    return _number(ctx, p, key, default=0.0)


def _parse_rtl(ctx: _Ctx, p: Mapping) -> ReturnToLaunch:
    return ReturnToLaunch()


def _parse_delay(ctx: _Ctx, p: Mapping) -> Delay:
    return Delay(seconds=_non_negative(ctx, p, "seconds", "s", required=True))


def _parse_change_speed(ctx: _Ctx, p: Mapping) -> ChangeSpeed:
    return ChangeSpeed(speed_m_s=_positive(ctx, p, "speed_m_s", "m/s", required=True))


_PARSERS: dict[str, Callable[[_Ctx, Mapping], MissionItem]] = {
    "takeoff": _parse_takeoff,
    "waypoint": _parse_waypoint,
    "lissajous": _parse_lissajous,
    "land": _parse_land,
    "rtl": _parse_rtl,
    "delay": _parse_delay,
    "change_speed": _parse_change_speed,
    "loiter_unlimited": _parse_loiter_unlimited,
    "loiter_turns": _parse_loiter_turns,
    "spline_waypoint": _parse_spline_waypoint,
    "condition_yaw": _parse_condition_yaw,
    "roi": _parse_roi,
    "roi_none": lambda ctx, p: RoiNone(),
    "jump": _parse_jump,
    "land_start": lambda ctx, p: LandStart(),
    "command": _parse_command,
}


def _parse_item(source: str, number: int, entry: Any) -> MissionItem:
    ctx = _Ctx(source, number)
    hint = "e.g. '- waypoint: {x: 5, y: 0, z: 5}'"
    if not isinstance(entry, dict):
        extra = ""
        if isinstance(entry, str) and entry in ITEM_KEYS:
            extra = f" (write '{entry}: {{}}')"
        raise ctx.fail(
            f"must be a mapping with exactly one key naming its kind, {hint}; "
            f"got {_describe(entry)}{extra}"
        )
    if len(entry) != 1:
        keys = ", ".join(str(k) for k in entry) or "no keys"
        raise ctx.fail(
            f"must be a mapping with exactly one key naming its kind, {hint}; "
            f"got {len(entry)} keys ({keys})"
        )
    ((kind, value),) = entry.items()
    kinds = tuple(ITEM_KEYS)
    if not isinstance(kind, str) or kind not in ITEM_KEYS:
        raise ctx.fail(
            f"unknown item kind '{kind}' (known: {', '.join(kinds)})"
            f"{_suggest(str(kind), kinds)}",
            key=str(kind),
        )
    ctx.kind = kind
    params = _params(ctx, value)
    _check_keys(ctx, params, ITEM_KEYS[kind])
    return _PARSERS[kind](ctx, params)


def _parse_home(source: str, value: Any) -> Home:
    ctx = _Ctx(source)
    if not isinstance(value, dict):
        raise ctx.fail(
            "key 'home' must be a mapping {lat_deg, lon_deg, alt_m}, "
            f"got {_describe(value)}", key="home"
        )
    home_ctx = _Ctx(source, section="home")
    _check_keys(home_ctx, value, HOME_KEYS)
    lat = _number(home_ctx, value, "lat_deg", required=True,
                  check=lambda v: -90.0 <= v <= 90.0, rule="between -90 and 90 degrees")
    lon = _number(home_ctx, value, "lon_deg", required=True,
                  check=lambda v: -180.0 <= v <= 180.0, rule="between -180 and 180 degrees")
    alt = _number(home_ctx, value, "alt_m", required=True)
    return Home(lat_deg=lat, lon_deg=lon, alt_m=alt)


def parse_mission(data: dict, source: str) -> Mission:
    """Validate a mission already read from YAML (``source`` names it in errors)."""
    ctx = _Ctx(source)
    if not isinstance(data, dict):
        raise ctx.fail(
            "the top level must be a mapping with 'name' and 'items' keys, "
            f"got {_describe(data)}"
        )
    _check_keys(ctx, data, TOP_KEYS, what="top-level key")
    if "version" in data:
        version = data["version"]
        if isinstance(version, bool) or version != FORMAT_VERSION:
            raise ctx.fail(
                f"key 'version' must be {FORMAT_VERSION} (the only format version), "
                f"got {_describe(version)}", key="version"
            )
    name = _string(ctx, data, "name", required=True)
    description = _string(ctx, data, "description", required=False)
    speed = _positive(ctx, data, "speed_m_s", "m/s", default=1.0)
    radius = _positive(ctx, data, "acceptance_radius_m", "m", default=0.2)
    home = _parse_home(source, data["home"]) if "home" in data else None
    if "items" not in data:
        raise ctx.fail("key 'items' is missing (it is required)", key="items")
    entries = data["items"]
    if not isinstance(entries, list):
        raise ctx.fail(f"key 'items' must be a list, got {_describe(entries)}", key="items")
    if not entries:
        raise ctx.fail("key 'items' is empty: a mission needs at least one item", key="items")
    items = tuple(_parse_item(source, i + 1, entry) for i, entry in enumerate(entries))
    _check_jumps(source, items)
    from autopilot.mission.yaml_fence import parse_areas  # it uses this module's helpers

    return Mission(
        name=name, items=items, description=description, speed_m_s=speed,
        acceptance_radius_m=radius, home=home, source=source, **parse_areas(data, source),
    )


def _check_jumps(source: str, items: tuple[MissionItem, ...]) -> None:
    """Every jump names another item of the mission."""
    for k, item in enumerate(items):
        if not isinstance(item, Jump):
            continue
        ctx = _Ctx(source, k + 1, "jump")
        if item.target >= len(items):
            raise ctx.fail(f"key 'item' must name an item of the mission (1..{len(items)}), "
                           f"got {item.target + 1}", key="item")
        if item.target == k:
            raise ctx.fail("key 'item' names the jump itself, which would never end",
                           key="item")


def load_mission(path: str | Path) -> Mission:
    """Read and validate a YAML mission file; raises MissionFileError."""
    source = str(path)
    data = _read_yaml(Path(path), source)
    if data is None:
        raise MissionFileError(f"{source}: the file is empty", source=source)
    return parse_mission(data, source)
