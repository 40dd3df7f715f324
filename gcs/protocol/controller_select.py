"""Which controller the vehicle flies, without the GCS naming any: CTRL_TYPE numbers and
the labels the vehicle announces.

The vehicle says ``Controller: <LABEL>`` in a STATUSTEXT at start and on every change of
its CTRL_TYPE parameter (``announced_controller`` reads it); the GCS shows the label it
last heard, or ``CTRL_TYPE n`` before any (``gcs.protocol.vehicle_state.Snapshot.controller``).

``ControllerSelect`` brings the vehicle to a wanted controller, I/O-free, driven by the
link (``start``, ``on_announcement``, ``poll`` on the GCS clock; it sets CTRL_TYPE
through a ``set_type(value, on_done)`` callable):

- a number (``"2"``): set CTRL_TYPE to it; the vehicle's refusal is the error;
- a label or name (``"se3"``, case-insensitive): done at once if the vehicle last
  announced it; otherwise CTRL_TYPE is stepped through 0, 1, 2, ... (the vehicle's
  present value last: setting it again would announce nothing) until the announcement
  after a set matches. A refused value ends the list: the error names the labels heard.
  A set that is accepted but not announced within ``announce_timeout_s`` is an error
  (the vehicle does not announce: give a CTRL_TYPE number).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field

from gcs.protocol.param_client import ParamSetHandle

ANNOUNCEMENT = "Controller:"
CTRL_TYPE = "CTRL_TYPE"
MAX_TYPES = 32
"""CTRL_TYPE values tried at most while looking for a label."""

SetType = Callable[[int, Callable[[ParamSetHandle], None]], ParamSetHandle]


def announced_controller(text: str) -> str | None:
    """The label of a ``Controller: <LABEL>`` STATUSTEXT, None for any other text."""
    if not text.startswith(ANNOUNCEMENT):
        return None
    label = text[len(ANNOUNCEMENT):].strip()
    return label or None


def parse_choice(text: str) -> int | str:
    """A ``--controller`` value: a CTRL_TYPE number (int) or a label (str); ValueError for
    an empty or negative one."""
    value = text.strip()
    if not value:
        raise ValueError("--controller needs a CTRL_TYPE number or a controller label")
    if value.lstrip("+-").isdigit():
        number = int(value)
        if number < 0:
            raise ValueError(f"CTRL_TYPE must be >= 0, got {number}")
        return number
    return value


@dataclass
class ControllerHandle:
    """A controller selection's fate; ``ctrl_type`` and ``label`` once known."""

    wanted: str
    done: bool = False
    accepted: bool = False
    error: str | None = None
    ctrl_type: int | None = None
    label: str | None = None
    _event: threading.Event = field(default_factory=threading.Event, repr=False)

    @property
    def message(self) -> str:
        """One line for the log."""
        if not self.done:
            return f"controller {self.wanted}: in progress"
        if self.accepted:
            name = f" ({self.label})" if self.label else ""
            return f"controller {self.wanted}: CTRL_TYPE {self.ctrl_type}{name}"
        return f"controller {self.wanted}: {self.error}"

    def wait(self, timeout_s: float | None = None) -> bool:
        return self._event.wait(timeout_s)

    def finish(self, error: str | None = None) -> None:
        self.done, self.accepted, self.error = True, error is None, error
        self._event.set()


class ControllerSelect:
    """Select a controller by CTRL_TYPE number or announced label (see module doc)."""

    def __init__(self, wanted: str, set_type: SetType, ctrl_type: int | None,
                 label: str | None, announce_timeout_s: float = 3.0) -> None:
        self.choice = parse_choice(wanted)
        self.handle = ControllerHandle(wanted.strip())
        self._set_type = set_type
        self._type, self._label = ctrl_type, label
        self._timeout_s = announce_timeout_s
        self._next = 0
        self._revisit: int | None = None
        self._exhausted = False  # a value was refused: no higher ones
        self._trying: int | None = None
        self._echoed = False
        self._heard: str | None = None
        self._deadline_s: float | None = None
        self.heard: list[str] = []

    @property
    def done(self) -> bool:
        return self.handle.done

    def start(self) -> ControllerHandle:
        """Begin (sets may go out now); returns the handle."""
        if isinstance(self.choice, int):
            self._try(self.choice)
        elif self._matches(self._label):
            self._finish_ok(self._type, self._label)
        else:
            self._step()
        return self.handle

    def on_announcement(self, label: str) -> None:
        """The vehicle announced ``label``."""
        self._label = label
        if label not in self.heard:
            self.heard.append(label)
        if self._trying is not None:
            self._heard = label
            if self._echoed:
                self._check()

    def poll(self, now_s: float) -> None:
        """Time out a set that was accepted but never announced."""
        if self.done or not self._echoed or isinstance(self.choice, int):
            return
        if self._deadline_s is None:
            self._deadline_s = now_s + self._timeout_s
        elif now_s >= self._deadline_s:
            self.handle.finish(
                f"CTRL_TYPE {self._trying} set, but the vehicle announced no "
                f"'Controller: <label>' within {self._timeout_s:g} s: give --controller "
                "as a CTRL_TYPE number")

    # ---- internals -----------------------------------------------------------------

    def _matches(self, label: str | None) -> bool:
        return label is not None and label.strip().lower() == str(self.choice).lower()

    def _finish_ok(self, ctrl_type: int | None, label: str | None) -> None:
        self.handle.ctrl_type, self.handle.label = ctrl_type, label
        self.handle.finish()

    def _step(self) -> None:
        """Try the next CTRL_TYPE value for a label."""
        while self._next < MAX_TYPES and not self._exhausted:
            value = self._next
            self._next += 1
            if value == self._type:
                if self._label is None:
                    self._revisit = value  # unknown label: try it once it is not current
                continue
            self._try(value)
            return
        self._no_such_label()

    def _try(self, value: int) -> None:
        self._trying, self._echoed, self._heard, self._deadline_s = value, False, None, None
        self._set_type(value, self._on_echo)

    def _on_echo(self, h: ParamSetHandle) -> None:
        if self.done:
            return
        if h.accepted:
            self._type = self._trying
            if isinstance(self.choice, int):
                self._finish_ok(self._trying, None)
                return
            self._echoed = True
            if self._heard is not None:
                self._check()
        elif h.echo is not None and not isinstance(self.choice, int):
            if h.echo == round(h.echo):
                self._type = int(round(h.echo))
            self._exhausted = True
            if self._revisit is not None and self._revisit != self._type:
                value, self._revisit = self._revisit, None
                self._try(value)
            else:
                self._no_such_label()
        else:
            self.handle.finish(h.message)

    def _check(self) -> None:
        if self._matches(self._heard):
            self._finish_ok(self._trying, self._heard)
        else:
            self._step()

    def _no_such_label(self) -> None:
        heard = ", ".join(self.heard) if self.heard else "nothing"
        self.handle.finish(f"the vehicle has no controller '{self.choice}' (CTRL_TYPE values "
                           f"it took announced: {heard})")
