"""``QGC WPL 110`` files (MAVProxy, Mission Planner; tab separated, row 0 home): read
and write.

``read_wpl`` returns ``(items, home)`` with the home item at seq 0 (``file_items``);
``write_wpl`` takes the same shape, a leading home item optional (it is rebuilt from
``home``).  Version 120 (no home row) is read too.  Errors are :class:`MissionFileError`
naming the file and the line.
"""

from __future__ import annotations

import math
from pathlib import Path

from autopilot.files import write_atomic
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.file_items import (
    check_latlon,
    read_text,
    strip_home,
    with_home,
    xy_from_file,
    xy_to_file,
)
from autopilot.mission.geo import e7_to_deg
from autopilot.mission.items.waypoint import CMD_NAV_WAYPOINT
from autopilot.mission.mav_frames import GLOBAL_FRAMES, INT32_MAX
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home

WPL_HEADER = "QGC WPL 110"

_WPL_INT_FIELDS = {0: "seq", 1: "current", 2: "frame", 3: "command", 11: "autocontinue"}
_WPL_FIELDS = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4",
               "x/latitude", "y/longitude", "z/altitude", "autocontinue")


def parse_wpl(text: str, source: str) -> tuple[list[MavItem], Home, dict[int, int]]:
    """(items with home at seq 0, home, seq -> line number) of QGC WPL text."""
    lines = text.splitlines()

    def fail(line_no: int | None, message: str) -> MissionFileError:
        where = f"{source}: line {line_no}: " if line_no else f"{source}: "
        return MissionFileError(where + message, source=source, item=line_no)

    header = lines[0].split() if lines else []
    if len(header) != 3 or header[:2] != ["QGC", "WPL"]:
        raise fail(1, f"not a QGC WPL file: the first line must be '{WPL_HEADER}'")
    if header[2] not in ("110", "120"):
        raise fail(1, f"WPL version {header[2]} is not supported (110, or 120 without home)")
    has_home_row = header[2] == "110"
    rows: list[MavItem] = []
    line_of: dict[int, int] = {}
    for line_no, raw in enumerate(lines[1:], start=2):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.split()
        if len(fields) != 12:
            raise fail(line_no, f"expected 12 tab-separated fields ({', '.join(_WPL_FIELDS)}), "
                                f"got {len(fields)}")
        values: list[float] = []
        for index, token in enumerate(fields):
            name = _WPL_FIELDS[index]
            try:
                if index in _WPL_INT_FIELDS:
                    values.append(int(token))
                else:
                    number = float(token)
                    values.append(math.nan if math.isnan(number) else number)
            except ValueError:
                kind = "an integer" if index in _WPL_INT_FIELDS else "a number"
                raise fail(line_no, f"field {index + 1} ({name}) must be {kind}, "
                                    f"got {token!r}") from None
        seq, current, frame, command = (int(v) for v in values[:4])
        if seq != len(rows):
            raise fail(line_no, f"seq {seq} out of order (expected {len(rows)})")
        if frame < 0 or command < 0:
            raise fail(line_no, "frame and command must be non-negative")
        x, y = values[8], values[9]
        if frame in GLOBAL_FRAMES and not (math.isnan(x) or math.isnan(y)):
            check_latlon(lambda t, n=line_no: fail(n, t), x, y)
        if has_home_row and seq == 0 and command == 0:
            command = CMD_NAV_WAYPOINT  # Mission Planner writes its home row with command 0
        rows.append(MavItem(seq=seq, frame=frame, command=command, current=current,
                            autocontinue=int(values[11]), param1=values[4], param2=values[5],
                            param3=values[6], param4=values[7], x=xy_from_file(frame, x),
                            y=xy_from_file(frame, y), z=values[10]))
        line_of[seq] = line_no
    if has_home_row:
        if not rows:
            raise fail(None, "no home row (row 0) after the header")
        first, rest = rows[0], rows[1:]
        known = (first.frame in GLOBAL_FRAMES and first.x not in (0, INT32_MAX)
                 and first.y not in (0, INT32_MAX))
        home = (Home(e7_to_deg(first.x), e7_to_deg(first.y), first.z) if known
                else _guess_home(rest))
        current = first.current
    else:
        rest, home, current = rows, _guess_home(rows), 1
        line_of = {seq + 1: n for seq, n in line_of.items()}
    return with_home(home, rest, current), home, line_of


def _guess_home(items: list[MavItem]) -> Home:
    """Home for a file that gives none: the first located item's lat/lon, altitude 0 AMSL."""
    for item in items:
        if item.frame in GLOBAL_FRAMES and item.x not in (0, INT32_MAX):
            return Home(e7_to_deg(item.x), e7_to_deg(item.y), 0.0)
    return Home()


def read_wpl(path: str | Path) -> tuple[list[MavItem], Home]:
    """Read a ``QGC WPL 110`` file: (items with the home item at seq 0, home from row 0).

    Row 0 is home (as MAVProxy, Mission Planner and QGroundControl write it).  When it is
    0, 0 (MAVProxy without a home) the first located item gives the lat/lon and the
    altitude is taken as 0 m AMSL; pass a home to :func:`load_any_mission` to override.
    """
    items, home, _lines = parse_wpl(read_text(Path(path)), str(path))
    return items, home


def _wpl_float(value: float) -> str:
    return "nan" if math.isnan(value) else repr(float(value))


def wpl_text(items: list[MavItem], home: Home) -> str:
    """``QGC WPL 110`` text: row 0 home (from ``home``), then the items from seq 1."""
    rows = [f"{WPL_HEADER}\n",
            "\t".join(["0", "1", "0", str(CMD_NAV_WAYPOINT), "0", "0", "0", "0",
                       repr(float(home.lat_deg)), repr(float(home.lon_deg)),
                       repr(float(home.alt_m)), "1"]) + "\n"]
    for k, item in enumerate(strip_home(items)):
        x, y = xy_to_file(item.frame, item.x), xy_to_file(item.frame, item.y)
        if item.frame in GLOBAL_FRAMES:
            xs = "nan" if math.isnan(x) else f"{x:.7f}"
            ys = "nan" if math.isnan(y) else f"{y:.7f}"
        else:
            xs, ys = _wpl_float(x), _wpl_float(y)
        fields = [str(k + 1), str(item.current), str(item.frame), str(item.command),
                  _wpl_float(item.param1), _wpl_float(item.param2), _wpl_float(item.param3),
                  _wpl_float(item.param4), xs, ys, _wpl_float(item.z), str(item.autocontinue)]
        rows.append("\t".join(fields) + "\n")
    return "".join(rows)


def write_wpl(path: str | Path, items: list[MavItem], home: Home) -> None:
    """Write a ``QGC WPL 110`` file (tab separated, row 0 home)."""
    write_atomic(path, wpl_text(items, home))

