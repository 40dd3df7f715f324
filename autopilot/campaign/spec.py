"""Campaign files (YAML, format version 1): a grid of offline flights and its sample.

The format is documented in ``missions/README.md`` ("Campaign files").  Every error is a
:class:`CampaignFileError` naming the file and the key (and the list entry, counted
from 1), in the mission loader's style, for example::

    missions/campaigns/bad.yaml: key 'controllers' entry 2: unknown controller 'lqr'
    (choose pid, ibsm or se3)

Everything a flight needs (missions, gains, vehicle parameters) is read and checked
here, on the machine that starts the campaign, before any worker starts; workers get
the parsed objects, not file names.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from autopilot.control import registry
from autopilot.control.gains import Gains, GainsFileError, load_gains_file
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.model import Mission
from autopilot.mission.yaml_check import (
    Place,
    check_keys,
    describe,
    read_number,
    read_string,
    suggest,
)
from autopilot.mission.yaml_text import read_yaml_file
from sim.layout import PLANT_NAMES
from sim.params import SimParams, load_sim_params
from sim.sensor_params import SENSINGS

FORMAT_VERSION = 1
TOP_KEYS = ("version", "name", "description", "missions", "controllers", "plants",
            "sensors", "wind_m_s", "wind_dir_deg", "mass_scale", "inertia_scale", "seeds", "gains",
            "sim_params", "max_time_s")
"""Allowed top-level keys, in documentation order."""


class CampaignFileError(MissionFileError):
    """A campaign file that cannot be used (``source`` the file, ``key`` the key)."""


class _CampaignCtx(Place):
    def fail(self, text: str, key: str | None = None) -> CampaignFileError:
        return CampaignFileError(f"{self.where()} {text}", source=self.source, key=key)


@dataclass(frozen=True)
class Campaign:
    """A parsed campaign: the grid's axes (each non-empty) and what every flight needs.

    ``missions`` maps each mission path as written in the file to the parsed Mission;
    ``gains`` maps a controller to its gains (others fly their shipped gains);
    ``wind_dir_deg`` None means uniform per seed; ``sensors`` what the controllers fly
    on, each of "ideal" (the true state) and "realistic" (``SensorParams()`` and the
    filter), default ("ideal",).
    """

    name: str
    source: str
    missions: dict[str, Mission]
    controllers: tuple[str, ...]
    plants: tuple[str, ...]
    wind_m_s: tuple[float, ...]
    mass_scale: tuple[float, ...]
    inertia_scale: tuple[float, ...]
    seeds: tuple[int, ...]
    wind_dir_deg: float | None = None
    gains: dict[str, Gains] = field(default_factory=dict)
    params: SimParams = field(default_factory=SimParams)
    max_time_s: float | None = None
    description: str = ""
    sensors: tuple[str, ...] = ("ideal",)


def _list(ctx: Place, data: Mapping, key: str, default: list | None = None) -> list:
    """A non-empty list (a lone scalar counts as a list of one)."""
    if key not in data:
        if default is None:
            raise ctx.fail(f"key '{key}' is missing (it is required)", key=key)
        return default
    value = data[key]
    if value is None or isinstance(value, dict):
        raise ctx.fail(f"key '{key}' must be a list, got {describe(value)}", key=key)
    values = value if isinstance(value, list) else [value]
    if not values:
        raise ctx.fail(f"key '{key}' is empty: the grid would have no flights", key=key)
    return values


def _entries(ctx: Place, data: Mapping, key: str, check: Any, rule: str,
             default: list | None = None) -> tuple[float, ...]:
    """The numbers of a list key, each checked against ``check`` (``rule`` says how)."""
    out = []
    for i, value in enumerate(_list(ctx, data, key, default)):
        entry = _CampaignCtx(ctx.source, section=f"key '{key}' entry {i + 1}")
        out.append(read_number(entry, {key: value}, key, check=check, rule=rule))
    if len(set(out)) != len(out):
        raise ctx.fail(f"key '{key}' lists a value twice", key=key)
    return tuple(out)


def _names(ctx: Place, data: Mapping, key: str, known: tuple[str, ...], what: str) -> tuple:
    out = []
    for i, value in enumerate(_list(ctx, data, key)):
        entry = _CampaignCtx(ctx.source, section=f"key '{key}' entry {i + 1}")
        if not isinstance(value, str) or value not in known:
            shown = f"'{value}'" if isinstance(value, str) else describe(value)
            raise entry.fail(f"unknown {what} {shown} (choose {', '.join(known)})"
                             f"{suggest(str(value), known)}", key=key)
        if value in out:
            raise ctx.fail(f"key '{key}' lists '{value}' twice", key=key)
        out.append(value)
    return tuple(out)


def _resolve(base: Path, name: str) -> Path:
    """A path as written: relative to the campaign file's folder if there, else to cwd."""
    p = Path(name).expanduser()
    if p.is_absolute():
        return p
    beside = base / p
    return beside if beside.exists() else p


def _missions(ctx: Place, data: Mapping, base: Path) -> dict[str, Mission]:
    out: dict[str, Mission] = {}
    for i, value in enumerate(_list(ctx, data, "missions")):
        entry = _CampaignCtx(ctx.source, section=f"key 'missions' entry {i + 1}")
        if not isinstance(value, str) or not value.strip():
            raise entry.fail(f"must be a mission file name, got {describe(value)}",
                             key="missions")
        if value in out:
            raise ctx.fail(f"key 'missions' lists '{value}' twice", key="missions")
        path = _resolve(base, value)
        if not path.is_file():
            raise entry.fail(f"mission file '{value}' not found (looked beside the "
                             f"campaign file and in {Path.cwd()})", key="missions")
        try:
            out[value] = load_any_mission(path)
        except MissionFileError as exc:
            raise entry.fail(f"mission file '{value}' cannot be used: {exc}",
                             key="missions") from None
    return out


def _seeds(ctx: Place, data: Mapping) -> tuple[int, ...]:
    if "seeds" not in data:
        raise ctx.fail("key 'seeds' is missing (a count, or a list of seeds)", key="seeds")
    value = data["seeds"]
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise ctx.fail(f"key 'seeds' must be a count >= 1, got {value}", key="seeds")
        return tuple(range(value))
    if not isinstance(value, list):
        raise ctx.fail(f"key 'seeds' must be a count or a list of seeds, got "
                       f"{describe(value)}", key="seeds")
    seeds = _list(ctx, data, "seeds")
    for i, s in enumerate(seeds):
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ctx.fail(f"key 'seeds' entry {i + 1} must be an integer >= 0, got "
                           f"{describe(s)}", key="seeds")
    if len(set(seeds)) != len(seeds):
        raise ctx.fail("key 'seeds' lists a seed twice", key="seeds")
    return tuple(seeds)


def _gains(ctx: Place, data: Mapping, base: Path, controllers: tuple) -> dict[str, Gains]:
    value = data.get("gains", {})
    if not isinstance(value, dict):
        raise ctx.fail("key 'gains' must be a mapping {controller: FILE}, got "
                       f"{describe(value)}", key="gains")
    sub = _CampaignCtx(ctx.source, section="gains")
    check_keys(sub, value, controllers, what="controller")
    out = {}
    for name, file in value.items():
        if not isinstance(file, str):
            raise sub.fail(f"key '{name}' must be a gains file name, got {describe(file)}",
                           key=name)
        try:
            sections = load_gains_file(_resolve(base, file))
        except GainsFileError as exc:
            raise sub.fail(f"key '{name}': {exc}", key=name) from None
        if name not in sections:
            raise sub.fail(f"key '{name}': gains file '{file}' has no '{name}:' section",
                           key=name)
        out[name] = sections[name]
    return out


def parse_campaign(data: Any, source: str, base: Path | None = None) -> Campaign:
    """Validate a campaign read from YAML; relative paths from ``base`` (or cwd)."""
    base = Path(".") if base is None else base
    ctx = _CampaignCtx(source)
    if not isinstance(data, dict):
        raise ctx.fail(f"the top level must be a mapping of keys, got {describe(data)}")
    check_keys(ctx, data, TOP_KEYS, what="top-level key")
    version = data.get("version")
    if isinstance(version, bool) or version != FORMAT_VERSION:
        raise ctx.fail(f"key 'version' must be {FORMAT_VERSION} (the only format version), "
                       f"got {describe(version)}", key="version")
    name = read_string(ctx, data, "name", required=True)
    controllers = _names(ctx, data, "controllers", registry.names(), "controller")
    plants = _names(ctx, data, "plants", tuple(PLANT_NAMES), "plant")
    sensors = (_names(ctx, data, "sensors", SENSINGS, "sensing") if "sensors" in data
               else ("ideal",))
    winds = _entries(ctx, data, "wind_m_s", lambda v: v >= 0.0, ">= 0 m/s")
    mass = _entries(ctx, data, "mass_scale", lambda v: v > 0.0, "> 0", default=[1.0])
    inertia = _entries(ctx, data, "inertia_scale", lambda v: v > 0.0, "> 0", default=[1.0])
    params = SimParams()
    if "sim_params" in data:
        file = read_string(ctx, data, "sim_params", required=True)
        try:
            params = load_sim_params(_resolve(base, file))
        except (OSError, ValueError) as exc:
            raise ctx.fail(f"key 'sim_params': {exc}", key="sim_params") from None
    return Campaign(
        name=name, source=source, missions=_missions(ctx, data, base),
        controllers=controllers, plants=plants, wind_m_s=winds, mass_scale=mass,
        inertia_scale=inertia, seeds=_seeds(ctx, data),
        wind_dir_deg=read_number(ctx, data, "wind_dir_deg", default=None),
        gains=_gains(ctx, data, base, controllers), params=params,
        max_time_s=read_number(ctx, data, "max_time_s", default=None, check=lambda v: v > 0,
                           rule="> 0 s"),
        description=read_string(ctx, data, "description", required=False),
        sensors=sensors)


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file; raises CampaignFileError."""
    source = str(path)
    try:
        data = read_yaml_file(Path(path), source)
    except CampaignFileError:
        raise
    except MissionFileError as exc:
        raise CampaignFileError(str(exc), source=source) from None
    if data is None:
        raise CampaignFileError(f"{source}: the file is empty", source=source)
    return parse_campaign(data, source, Path(path).resolve().parent)
