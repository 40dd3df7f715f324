"""The error of every mission-file reader: YAML missions, fleet and campaign files,
QGroundControl ``.plan`` and QGC WPL files."""

from __future__ import annotations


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
