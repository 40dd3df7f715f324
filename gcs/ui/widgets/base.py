"""A Message base for state updates that supersede each other."""

from __future__ import annotations

from textual.message import Message


class Replaceable(Message):
    """An update that a newer update of the same class makes stale: when several wait in
    a widget's queue only the newest is handled, so a fast stream never backs up the UI."""

    def can_replace(self, message: Message) -> bool:
        return type(message) is type(self)


def fmt(value: float | None, spec: str = ".2f", unit: str = "") -> str:
    """A number for a panel, '-' when unknown."""
    if value is None:
        return "-"
    return f"{format(value, spec)}{unit}"


class Throttle:
    """Batch paints onto the app's repaint tick (``GcsApp.REPAINT_HZ``).

    ``due(now)``: paint at once only after a quiet spell of ``idle_s`` (a lone update
    shows immediately); otherwise the widget is marked ``dirty`` and ``flush`` on the
    next tick paints it, together with the other widgets, in one frame.
    """

    def __init__(self, idle_s: float = 0.5) -> None:
        self.idle_s = idle_s
        self.dirty = False
        self._last_s = -1e9

    def due(self, now_s: float) -> bool:
        """True (and clean) if a paint may happen now; else marks dirty."""
        if now_s - self._last_s >= self.idle_s:
            self._last_s = now_s
            self.dirty = False
            return True
        self.dirty = True
        return False

    def flush(self, now_s: float) -> bool:
        """True (and clean) if a deferred paint is pending."""
        if not self.dirty:
            return False
        self._last_s = now_s
        self.dirty = False
        return True
