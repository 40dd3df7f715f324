"""``rtl``: return to launch: climb to the RTL altitude if lower, fly home or to a rally
point, land.

MAVLink: NAV_RETURN_TO_LAUNCH (20), frame MISSION, no parameters.  The destination is
chosen when the item starts, by AP_Rally's rule (``areas.rtl_destination``) among the
item's rally points; ``rtl_item`` / ``with_rtl`` give a mission's RTLs the vehicle's
rally points and fence ceiling.  Flown as ArduCopter's RTL: the climb, the leg at the
return altitude, a hold of ``rtl_loiter_s`` above the destination, the descent; the
region of interest ends (RTL flies with its own heading).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from autopilot.mission.areas import FenceSettings, RallyPoint, RallySettings, rtl_destination
from autopilot.mission.items.kind import (
    NO_POSITION,
    ItemDecoder,
    ItemEncoder,
    ItemKind,
    MavCommand,
    MavFields,
    Pairs,
    Row,
)
from autopilot.mission.items.pilot import Pilot
from autopilot.mission.mav_frames import FRAME_MISSION
from autopilot.mission.model import Mission, MissionItem
from autopilot.mission.yaml_check import Place

CMD_NAV_RETURN_TO_LAUNCH = 20


@dataclass(frozen=True)
class ReturnToLaunch(MissionItem):
    """Climb to the RTL altitude if lower, fly home or to a rally point, land.

    Without ``rally`` points it returns home.  With them the destination is chosen when
    the item starts, by AP_Rally's rule (``areas.rtl_destination``) with
    ``rally_limit_km`` (RALLY_LIMIT_KM, km) and ``rally_incl_home`` (RALLY_INCL_HOME).
    The return altitude (m above home) is the highest of RTL_ALT, the present altitude
    and the rally point's; ``max_alt_m`` (the fence ceiling less its margin) caps it, but
    never below the present altitude (ArduCopter's RTL).
    """

    rally: tuple[RallyPoint, ...] = ()
    rally_limit_km: float = 0.3
    rally_incl_home: bool = True
    max_alt_m: float | None = None


def rtl_item(rally: Sequence[RallyPoint], rally_settings: RallySettings,
             fence_settings: FenceSettings) -> ReturnToLaunch:
    """The RTL to fly with these rally points and settings (see ``ReturnToLaunch``)."""
    return ReturnToLaunch(tuple(rally), rally_settings.limit_km, rally_settings.include_home,
                          fence_settings.rtl_ceiling_m)


def with_rtl(mission: Mission, rtl: ReturnToLaunch) -> Mission:
    """``mission`` with every RTL item replaced by ``rtl`` (rally points, ceiling)."""
    if not any(isinstance(i, ReturnToLaunch) for i in mission.items):
        return mission
    items = tuple(rtl if isinstance(i, ReturnToLaunch) else i for i in mission.items)
    return replace(mission, items=items)


def parse(place: Place, p: Mapping[str, Any]) -> ReturnToLaunch:
    return ReturnToLaunch()


def dump(item: ReturnToLaunch) -> Pairs:
    return []


def encode(item: ReturnToLaunch, enc: ItemEncoder) -> None:
    enc.add(CMD_NAV_RETURN_TO_LAUNCH, FRAME_MISSION)


def decode(mav: MavFields, dec: ItemDecoder) -> ReturnToLaunch:
    return ReturnToLaunch()


def fly(item: ReturnToLaunch, pilot: Pilot) -> None:
    """Climb to the return altitude if lower, fly to home or the rally point the item
    chooses at that altitude, hold there ``rtl_loiter_s``, land."""
    yaw, _ = pilot.begin()
    pilot.clear_roi()
    here, s = pilot.here, pilot.settings
    dest = rtl_destination(here[0], here[1], item.rally,
                           RallySettings(item.rally_limit_km, item.rally_incl_home))
    now_alt = -here[2]
    alt = max(now_alt, s.rtl_alt_m, 0.0 if dest is None else dest.alt_m)
    if item.max_alt_m is not None and alt > item.max_alt_m:
        alt = max(now_alt, item.max_alt_m)
    top = (here[0], here[1], -alt)
    if abs(top[2] - here[2]) > 1e-6:
        pilot.line(here, top, s.climb_speed_m_s, yaw, yaw)
    end = (0.0, 0.0, -alt) if dest is None else (dest.north_m, dest.east_m, -alt)
    pilot.line(top, end, pilot.speed_m_s, yaw, yaw)
    if s.rtl_loiter_s > 0.0:
        pilot.hold(end, yaw, s.rtl_loiter_s)
    pilot.land(end, s.descent_speed_m_s, yaw)


def row(item: ReturnToLaunch) -> Row:
    return "rtl", "-", "-", "-", ""


KIND = ItemKind(
    key="rtl", item_type=ReturnToLaunch, yaml_keys=(), yaml_example="{}",
    parse=parse, dump=dump,
    commands=(MavCommand(CMD_NAV_RETURN_TO_LAUNCH, "NAV_RETURN_TO_LAUNCH",
                         frozenset(range(1, 8)), NO_POSITION),),
    encode=encode, decode=decode, fly=fly, row=row,
)
