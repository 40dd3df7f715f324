"""MAVLink items in mission files (.plan, QGC WPL): x/y as the files hold them, the home
item, and reading the text.

Positions are MISSION_ITEM_INT style inside (degE7, metres * 1e4); the files hold
degrees and metres, and NaN in a file stands for INT32_MAX ("unset") in x/y.  Readers
return the items as a vehicle holds them: ``items[0]`` is the home item (see
:func:`autopilot.mission.codec.is_home_item`), the mission follows from seq 1.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from autopilot.mission.codec import home_item, is_home_item
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.geo import deg_to_e7, e7_to_deg
from autopilot.mission.items.jump import CMD_DO_JUMP
from autopilot.mission.mav_frames import GLOBAL_FRAMES, INT32_MAX, LOCAL_FRAMES
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home


def xy_from_file(frame: int, value: float) -> int:
    """A file's x or y (deg or m, NaN = unset) as the MISSION_ITEM_INT integer."""
    if math.isnan(value):
        return INT32_MAX
    if frame in GLOBAL_FRAMES:
        return deg_to_e7(value)
    if frame in LOCAL_FRAMES:
        return int(round(value * 1e4))
    return int(round(value))


def xy_to_file(frame: int, value: int) -> float:
    """The MISSION_ITEM_INT x or y as the file's float (deg or m, NaN = unset)."""
    if value == INT32_MAX:
        return math.nan
    if frame in GLOBAL_FRAMES:
        return e7_to_deg(value)
    if frame in LOCAL_FRAMES:
        return value / 1e4
    return float(value)


def strip_home(items: list[MavItem]) -> list[MavItem]:
    """The items after home, numbered as a vehicle numbers them (home = seq 0).

    Items without a home item (MAVSDK style, the first flown item at seq 0) move up by
    one, and so do their DO_JUMP targets, which count from that first item.
    """
    if items and is_home_item(items[0]):
        return list(items[1:])
    return [replace(item, seq=item.seq + 1,
                    param1=item.param1 + 1 if item.command == CMD_DO_JUMP else item.param1)
            for item in items]


def with_home(home: Home, rest: list[MavItem], current: int = 1) -> list[MavItem]:
    """Home item at seq 0, ``rest`` renumbered from 1."""
    first = replace(home_item(home), current=current)
    return [first] + [replace(item, seq=k + 1) for k, item in enumerate(rest)]


def check_latlon(fail: Any, lat: float, lon: float) -> None:
    if not (math.isfinite(lat) and -90.0 <= lat <= 90.0):
        raise fail(f"latitude must be between -90 and 90 degrees, got {lat}")
    if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
        raise fail(f"longitude must be between -180 and 180 degrees, got {lon}")


def read_text(path: Path) -> str:
    source = str(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MissionFileError(f"{source}: file not found", source=source) from None
    except IsADirectoryError:
        raise MissionFileError(f"{source}: is a directory, not a file", source=source) from None
    except UnicodeDecodeError as exc:
        raise MissionFileError(f"{source}: not UTF-8 text (byte {exc.start})",
                               source=source) from None
    except OSError as exc:
        raise MissionFileError(f"{source}: cannot read: {exc.strerror}", source=source) from None

