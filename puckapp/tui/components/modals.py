"""Modal dialogs: confirm, player add/edit, help. They return their result with dismiss()."""

from __future__ import annotations

from dataclasses import dataclass

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Label, Markdown, Select, Static


class ConfirmModal(ModalScreen[bool]):
    """Yes / no question; y or enter confirms, n or escape cancels."""

    BINDINGS = [Binding("y", "answer(True)", "Yes"), Binding("n,escape", "answer(False)", "No")]

    def __init__(self, question: str, yes: str = "Delete") -> None:
        super().__init__()
        self.question = question
        self.yes = yes

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Static(self.question, classes="question")
            with Horizontal(classes="buttons"):
                yield Button(f"{self.yes} (y)", variant="error", id="yes", compact=True)
                yield Button("Cancel (n)", id="no", compact=True)

    def on_mount(self) -> None:
        self.query_one("#no", Button).focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_answer(self, value: bool) -> None:
        self.dismiss(value)


@dataclass(frozen=True)
class PlayerInput:
    """What the player form returns."""

    name: str
    hand: str
    notes: str


class PlayerModal(ModalScreen["PlayerInput | None"]):
    """Add or edit a player: name, shooting hand (L/R), notes. ctrl+s or enter saves."""

    BINDINGS = [Binding("escape", "cancel", "Cancel"), Binding("ctrl+s", "save", "Save")]

    def __init__(self, title: str, name: str = "", hand: str = "R", notes: str = "") -> None:
        super().__init__()
        self.title_text = title
        self.initial = PlayerInput(name, hand, notes)

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.title_text, classes="dialog-title")
            yield Label("Name")
            yield Input(self.initial.name, placeholder="e.g. Alex Smith", id="player-name", compact=True)
            yield Label("Shoots (hand)")
            yield Select([("Left (L)", "L"), ("Right (R)", "R")], value="L" if self.initial.hand == "L" else "R",
                         allow_blank=False, id="player-hand", compact=True)
            yield Label("Notes")
            yield Input(self.initial.notes, placeholder="optional", id="player-notes", compact=True)
            yield Static("", id="player-error", classes="error-text")
            with Horizontal(classes="buttons"):
                yield Button("Save (ctrl+s)", variant="primary", id="save", compact=True)
                yield Button("Cancel (esc)", id="cancel", compact=True)

    def on_mount(self) -> None:
        self.query_one("#player-name", Input).focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self.action_save()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "save":
            self.action_save()
        else:
            self.dismiss(None)

    def action_cancel(self) -> None:
        self.dismiss(None)

    def action_save(self) -> None:
        name = self.query_one("#player-name", Input).value.strip()
        if not name:
            self.query_one("#player-error", Static).update("Name must not be empty")
            self.query_one("#player-name", Input).focus()
            return
        hand = "L" if self.query_one("#player-hand", Select).value == "L" else "R"
        self.dismiss(PlayerInput(name, hand, self.query_one("#player-notes", Input).value.strip()))


HELP = """\
# puckapp — keys

| Key | Where | What |
|---|---|---|
| `1`…`6` | everywhere | Players, Sessions, Import, Watch, Shots, Reports |
| `?` / `f1` | everywhere | this help |
| `ctrl+p` | everywhere | command palette (type to search actions) |
| `q` / `ctrl+q` | everywhere | quit |
| `tab` / `shift+tab` | everywhere | move between fields |
| `a` `e` `d` | Players | add, edit, delete the selected player |
| `n` | Sessions | new session (date, air, reference marker, targets) |
| `ctrl+s` | forms | save |
| `ctrl+t` | new session | add the target typed in the target row |
| `ctrl+l` | new session | list the markers of the sample capture (stillest first; enter picks) |
| `enter` / `a` | Import tree | add the highlighted file / the highlighted file or whole folder |
| `ctrl+r` | Import | run the import |
| `x` | Import | clear the chosen files |
| `ctrl+r` | Watch | start / stop watching the folder |
| `enter` | Shots | open the shot: trajectory and target face |
| `g` | Reports | generate the PDF for the chosen player and session |
| `r` | lists | reload from the database |
| `escape` | dialogs, shot view | back |

Units: speeds m/s, spin rev/s, angles degrees, impact x (right +) and z (up +) in cm
from the target centre. Offsets c of the target setup are in metres along the global axes
(+X right, +Y toward the target, +Z up), from the reference marker to the target centre.
"""


class HelpModal(ModalScreen[None]):
    BINDINGS = [Binding("escape,q,question_mark,f1", "dismiss_help", "Close")]

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog help"):
            yield Markdown(HELP)
            yield Button("Close (esc)", id="close", compact=True)

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(None)

    def action_dismiss_help(self) -> None:
        self.dismiss(None)
