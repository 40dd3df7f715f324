"""The log: vehicle STATUSTEXT, command results, transfer results and errors."""

from __future__ import annotations

import time

from rich.text import Text
from textual.message import Message
from textual.widgets import RichLog

STYLES = {"info": "", "warning": "yellow", "error": "bold red"}


class LogPanel(RichLog):
    """A scrolling log; ``LogPanel.Line`` adds one line (never dropped)."""

    class Line(Message):
        """One log line: ``level`` info, warning or error; ``wall_s`` Unix time."""

        def __init__(self, level: str, text: str, wall_s: float | None = None) -> None:
            super().__init__()
            self.level, self.text = level, text
            self.wall_s = time.time() if wall_s is None else wall_s

    def __init__(self, *, id: str | None = None, max_lines: int = 1000) -> None:  # noqa: A002
        super().__init__(id=id, max_lines=max_lines, wrap=True, markup=False)
        self.border_title = "Log"
        self.texts: list[str] = []

    def on_log_panel_line(self, message: LogPanel.Line) -> None:
        message.stop()
        self.add(message.level, message.text, message.wall_s)

    def add(self, level: str, text: str, wall_s: float | None = None) -> None:
        """Append a line now (from the UI thread)."""
        stamp = time.strftime("%H:%M:%S", time.localtime(time.time() if wall_s is None
                                                          else wall_s))
        self.texts.append(text)
        del self.texts[:-200]
        self.write(Text.assemble((stamp + " ", "dim"), (text, STYLES.get(level, ""))))
