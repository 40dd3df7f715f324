"""Flight modes (ArduCopter's numbers, docs/design.md §7) and what entering one does.

- 0 STABILIZE, 2 ALT_HOLD, 5 LOITER, 16 POSHOLD, 17 BRAKE: idle on the ground; in the
  air they hold the position where they were entered.  There are no RC sticks, so
  STABILIZE and ALT_HOLD are position holds too (a simplification: the controllers here
  are position loops).  BRAKE is what MAVSDK's ``hold()`` asks an ArduCopter for.
- 3 AUTO: flies the loaded plan (arming in AUTO, or entering AUTO while armed, starts
  it).  Leaving AUTO pauses it; re-entering resumes the current item, or restarts a
  completed mission.
- 4 GUIDED: takeoff, reposition and streamed targets; without targets it holds.
- 6 RTL: climb to the RTL altitude if lower, fly home, land, disarm (a plan's
  DO_LAND_START does not change that, as in ArduCopter).
- 9 LAND: descend where it is, disarm on touchdown.
- 27 AUTO_RTL (ArduCopter 4.3's "Auto RTL"): fly the plan from its first DO_LAND_START
  on (MISSION_CURRENT and MISSION_ITEM_REACHED as in AUTO).  Entered as ArduCopter
  enters it: by a mode change to 27, by MAV_CMD_DO_LAND_START, or by a failsafe whose
  action asks for it (FS_GCS_ENABLE 6, "Auto DO_LAND_START or RTL": RTL without a
  landing sequence).  Refused without a landing sequence or on the ground.

RTL, LAND and AUTO_RTL cannot be armed in: entering one armed on the ground disarms.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from autopilot.flight.navigator import Navigator
from autopilot.flight.stepping import ReferenceSource, is_landing
from autopilot.mission.items.land import Land
from autopilot.mission.items.rtl import ReturnToLaunch
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.model import Mission


class Mode(IntEnum):
    """ArduCopter custom_mode numbers."""

    STABILIZE = 0
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    LAND = 9
    POSHOLD = 16
    BRAKE = 17
    AUTO_RTL = 27


HOLD_MODES = frozenset({Mode.STABILIZE, Mode.ALT_HOLD, Mode.GUIDED, Mode.LOITER,
                        Mode.POSHOLD, Mode.BRAKE})
UNARMABLE_MODES = frozenset({Mode.RTL, Mode.LAND, Mode.AUTO_RTL})
POSITION_MODES = frozenset({Mode.AUTO, Mode.GUIDED, Mode.LOITER, Mode.RTL, Mode.POSHOLD,
                            Mode.BRAKE, Mode.AUTO_RTL})
"""Modes that need a position estimate (the EKF failsafe acts in them, as ArduCopter's)."""
MISSION_MODES = frozenset({Mode.AUTO, Mode.AUTO_RTL})
"""Modes that fly the loaded plan (leaving one pauses it)."""


class LandedState(IntEnum):
    """MAV_LANDED_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


def landed_state(source: ReferenceSource | None) -> LandedState:
    """MAV_LANDED_STATE of a vehicle following ``source`` (None: on the ground)."""
    if source is None:
        return LandedState.ON_GROUND
    if isinstance(source, Navigator):
        if is_landing(source):
            return LandedState.LANDING
        if isinstance(source.item, Takeoff):
            return LandedState.TAKEOFF
    return LandedState.IN_AIR


@dataclass(frozen=True)
class Entry:
    """What entering a mode does, in this order: pause the mission (leaving AUTO), start
    the mission (AUTO, armed), disarm (armed on the ground in an unarmable mode), hold
    where the vehicle is, or fly a one-item mission (RTL, LAND); ``land_start``: fly the
    plan from its DO_LAND_START (AUTO_RTL)."""

    pause_mission: bool = False
    start_mission: bool = False
    land_start: bool = False
    disarm: bool = False
    hold: bool = False
    fly: Mission | None = None


def entry(old: Mode, new: Mode, armed: bool, flying: bool, cruise_speed_m_s: float) -> Entry:
    """What switching from ``old`` to ``new`` (a different, allowed mode) does."""
    pause = old in MISSION_MODES and new != old
    if new == Mode.AUTO:
        return Entry(pause, start_mission=armed)
    if not flying:
        return Entry(pause, disarm=armed and new in UNARMABLE_MODES)
    if new == Mode.AUTO_RTL:
        return Entry(pause, land_start=True)
    if new in HOLD_MODES:
        return Entry(pause, hold=True)
    if new == Mode.RTL:
        return Entry(pause, fly=Mission("rtl", (ReturnToLaunch(),), speed_m_s=cruise_speed_m_s))
    return Entry(pause, fly=Mission("land", (Land(),)))
