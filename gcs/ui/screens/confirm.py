"""A yes/no question over the screen, answered from the keyboard: ``y`` yes, ``n`` or
``Esc`` no. Pushed with a callback, it dismisses with True or False."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Footer, Label


class ConfirmScreen(ModalScreen[bool]):
    """``question`` (one line, e.g. 'Arm and start the mission? y/n') above ``detail``."""

    BINDINGS = [
        Binding("y", "answer(True)", "Yes"),
        Binding("n", "answer(False)", "No"),
        Binding("escape", "cancel", "Cancel"),  # own action: the Footer shows one key per action
    ]

    def __init__(self, question: str, detail: str = "", *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.question = question
        self.detail = detail

    def compose(self) -> ComposeResult:
        with Vertical(id="confirm-box"):
            yield Label(self.question, id="confirm-question")
            if self.detail:
                yield Label(self.detail, id="confirm-detail")
        yield Footer()

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)

    def action_cancel(self) -> None:
        self.dismiss(False)
