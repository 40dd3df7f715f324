"""The MAVLink codec's encoder and decoder of single items: local metres <-> the
MISSION_ITEM_INT fields of one frame, and checked parameters.

The item kinds (``autopilot.mission.items``) encode and decode through these (typed
there as ``ItemEncoder`` / ``ItemDecoder``); ``autopilot.mission.codec`` drives them over
a whole mission.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

from autopilot.mission.geo import deg_to_e7, e7_to_deg, global_to_local, local_to_global
from autopilot.mission.items import registry
from autopilot.mission.mav_frames import (
    ABSOLUTE_FRAMES,
    FRAME_GLOBAL,
    FRAME_GLOBAL_TERRAIN_ALT,
    FRAME_GLOBAL_TERRAIN_ALT_INT,
    FRAME_LOCAL_NED,
    FRAME_MISSION,
    INT32_MAX,
    RELATIVE_FRAMES,
    MissionCodecError,
    command_name,
    f32,
    frame_name,
)
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home


class MavEncoder:
    """Builds MavItems for one frame; positions from local metres (``ItemEncoder``)."""

    def __init__(self, home: Home, frame: int, *, acceptance_radius_m: float,
                 cruise_m_s: float, lissajous: str, sample_spacing_m: float) -> None:
        self.home = home
        self.frame = frame
        self.acceptance_radius_m = acceptance_radius_m
        self.cruise_m_s = cruise_m_s
        self.lissajous = lissajous
        self.sample_spacing_m = sample_spacing_m
        self.index = 0
        self.items: list[MavItem] = []
        self._fixes: list[Callable[[Sequence[int]], None]] = []

    def add(self, command: int, frame: int | None = None, **fields: float | int) -> int:
        seq = len(self.items)
        self.items.append(MavItem(seq=seq, frame=self.frame if frame is None else frame,
                                  command=command, **fields))
        return seq

    def position(self, north_m: float | None, east_m: float | None, alt_m: float
                 ) -> dict[str, float | int]:
        """x, y, z fields for a local point (None north/east = current position)."""
        if self.frame == FRAME_LOCAL_NED:
            if north_m is None or east_m is None:
                return {"x": INT32_MAX, "y": INT32_MAX, "z": 0.0 - alt_m}
            x, y = int(round(north_m * 1e4)), int(round(east_m * 1e4))
            return {"x": x, "y": y, "z": 0.0 - alt_m}
        z = alt_m + self.home.alt_m if self.frame == FRAME_GLOBAL else alt_m
        if north_m is None or east_m is None:
            return {"x": 0, "y": 0, "z": z}
        lat, lon = local_to_global(north_m, east_m, self.home)
        return {"x": deg_to_e7(lat), "y": deg_to_e7(lon), "z": z}

    def after_all(self, fix: Callable[[Sequence[int]], None]) -> None:
        self._fixes.append(fix)

    def patch(self, seq: int, **fields: float | int) -> None:
        self.items[seq] = replace(self.items[seq], **fields)

    def finish(self, first_seq: Sequence[int]) -> None:
        """Run the ``after_all`` fixes, in order (``first_seq`` as they take it)."""
        for fix in self._fixes:
            fix(first_seq)


def command_label(command: int) -> str:
    """A command as the codec's errors name it: 'NAV_WAYPOINT', 'MAV_CMD_DO_SET_SERVO'."""
    found = registry.command_kind(command)
    return found[1].name if found is not None and found[1].name else command_name(command)


class MavDecoder:
    """Turns one MavItem's fields into local metres and checked numbers (``ItemDecoder``)."""

    def __init__(self, home: Home) -> None:
        self.home = home

    def fail(self, item: MavItem, text: str) -> MissionCodecError:
        label = command_label(item.command)
        return MissionCodecError(f"seq {item.seq} ({label}): {text}", seq=item.seq,
                                 label=label, detail=text)

    def altitude(self, item: MavItem) -> float:
        if not math.isfinite(item.z):
            raise self.fail(item, f"altitude z must be a finite number, got {item.z}")
        if item.frame in ABSOLUTE_FRAMES:
            return round(f32(item.z) - self.home.alt_m, 4)
        if item.frame in RELATIVE_FRAMES:
            return f32(item.z)
        if item.frame == FRAME_LOCAL_NED:
            return -f32(item.z)
        raise self.frame_error(item)

    def horizontal(self, item: MavItem, optional: bool) -> tuple[float | None, float | None]:
        """(north_m, east_m); (None, None) for 'current position' when ``optional``."""
        if item.frame in ABSOLUTE_FRAMES + RELATIVE_FRAMES:
            if optional and (INT32_MAX in (item.x, item.y) or (item.x == 0 and item.y == 0)):
                return None, None
            lat, lon = e7_to_deg(item.x), e7_to_deg(item.y)
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                raise self.fail(item, f"latitude/longitude out of range: {lat}, {lon}")
            north, east = global_to_local(lat, lon, self.home)
            return round(north, 4) + 0.0, round(east, 4) + 0.0  # + 0.0: no -0.0
        if item.frame == FRAME_LOCAL_NED:
            if optional and INT32_MAX in (item.x, item.y):
                return None, None
            return item.x / 1e4, item.y / 1e4
        raise self.frame_error(item)

    def frame_error(self, item: MavItem) -> MissionCodecError:
        if item.frame in (FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT):
            why = "terrain-relative altitude is not supported"
        elif item.frame == FRAME_MISSION:
            why = "this command needs a position, which MAV_FRAME_MISSION does not carry"
        else:
            why = "supported frames: 0/5 global AMSL, 3/6 global relative, 1 local NED"
        return self.fail(item, f"frame {item.frame} ({frame_name(item.frame)}): {why}")

    def param(self, item: MavItem, name: str, value: float, *,
              minimum: float | None = None, strict: bool = False, unit: str = "") -> float:
        """A finite parameter (optionally >= or > ``minimum``), float32 noise removed."""
        if not math.isfinite(value):
            raise self.fail(item, f"{name} must be a finite number, got {value}")
        if minimum is not None and not (value > minimum if strict else value >= minimum):
            rule = f"{'>' if strict else '>='} {minimum:g} {unit}".rstrip()
            raise self.fail(item, f"{name} must be {rule}, got {value}")
        return f32(value)

    def whole(self, item: MavItem, name: str, value: float, minimum: int) -> int:
        """A parameter that must be a whole number >= ``minimum``."""
        if not (math.isfinite(value) and float(value).is_integer() and value >= minimum):
            raise self.fail(item, f"{name} must be a whole number >= {minimum}, got {value}")
        return int(value)
