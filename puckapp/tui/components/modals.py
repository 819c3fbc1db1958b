"""Modal dialogs: confirm, player add/edit, help, and the guard that asks before a changed form is
thrown away. Dialogs that save do it themselves and stay open on an error, keeping what was typed."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rich.markup import escape
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Label, Select, Static

from puckapp.tui.components.fields import TextField


class ConfirmModal(ModalScreen[bool]):
    """Yes / no question; y confirms, n or escape cancels (enter presses the focused button)."""

    BINDINGS = [Binding("y", "answer(True)", "Yes"), Binding("n,escape", "answer(False)", "No")]

    def __init__(self, question: str, yes: str = "Delete", no: str = "Cancel") -> None:
        super().__init__()
        self.question = question
        self.yes = yes
        self.no = no

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Static(self.question, classes="question", markup=False)
            with Horizontal(classes="buttons"):
                yield Button(f"{self.yes} (y)", variant="error", id="yes", compact=True)
                yield Button(f"{self.no} (n)", id="no", compact=True)

    def on_mount(self) -> None:
        self.query_one("#no", Button).focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_answer(self, value: bool) -> None:
        self.dismiss(value)


def form_values(screen) -> tuple:
    """What is typed and chosen on a screen (its inputs and selects), to see whether it changed."""
    out = []
    for w in screen.query("Input, Select"):
        out.append((w.id, str(w.value)))
    return tuple(out)


class GuardedForm:
    """Mixin for a screen or dialog with fields: escape asks before it throws changes away.

    Call `self.mark_clean()` once the fields hold their initial values; `action_cancel` dismisses
    at once when nothing changed, else asks.
    """

    _clean: tuple = ()

    def mark_clean(self) -> None:
        self._clean = form_values(self) + self.extra_state()

    def extra_state(self) -> tuple:
        """More state than fields (e.g. targets added to a table); subclasses override."""
        return ()

    @property
    def dirty(self) -> bool:
        return (form_values(self) + self.extra_state()) != self._clean

    def action_cancel(self) -> None:
        if not self.dirty:
            self.dismiss(None)  # type: ignore[attr-defined]
            return

        def answer(yes: bool | None) -> None:
            if yes:
                self.dismiss(None)  # type: ignore[attr-defined]
        self.app.push_screen(  # type: ignore[attr-defined]
            ConfirmModal("Discard what you typed in this form?", yes="Discard", no="Keep editing"), answer)


class SavingDialog:
    """Mixin for a dialog that saves itself: `submit(value)` runs `save_fn(value)` in a worker and
    closes with its result, or stays open with the error under the fields (nothing typed is lost)."""

    save_fn: Callable[[Any], Any] | None = None
    error_id = "dialog-error"

    def submit(self, value: Any) -> None:
        if self.save_fn is None:
            self.dismiss(value)  # type: ignore[attr-defined]
            return
        save = self.save_fn
        self.query_one(f"#{self.error_id}", Static).update("saving…")  # type: ignore[attr-defined]
        self._save_worker = self.run_worker(lambda: save(value), thread=True,  # type: ignore[attr-defined]
                                                name="save", group="dialog-save", exit_on_error=False)

    def on_worker_state_changed(self, event) -> None:
        from textual.worker import WorkerState

        if getattr(self, "_save_worker", None) is not event.worker:
            return
        if event.state == WorkerState.SUCCESS:
            self.dismiss(event.worker.result)  # type: ignore[attr-defined]
        elif event.state == WorkerState.ERROR:
            self.show_error(str(event.worker.error))

    def show_error(self, text: str) -> None:
        self.query_one(f"#{self.error_id}", Static).update(escape(text))  # type: ignore[attr-defined]


@dataclass(frozen=True)
class PlayerInput:
    """What the player form returns."""

    name: str
    hand: str
    notes: str


class PlayerModal(SavingDialog, GuardedForm, ModalScreen[Any]):
    """Add or edit a player: name, shooting hand (L/R), notes. ctrl+s or enter saves.

    `save(PlayerInput)` runs in a worker; the dialog closes with its result, or stays open showing
    the error (a name already taken...) with everything typed kept.
    """

    BINDINGS = [Binding("escape", "cancel", "Cancel"), Binding("ctrl+s", "save", "Save")]
    error_id = "player-error"

    def __init__(self, title: str, name: str = "", hand: str = "R", notes: str = "",
                 save: Callable[[PlayerInput], Any] | None = None) -> None:
        super().__init__()
        self.title_text = title
        self.initial = PlayerInput(name, hand, notes)
        self.save_fn = save

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.title_text, classes="dialog-title")
            yield Label("Name")
            yield TextField(self.initial.name, placeholder="e.g. Alex Smith", id="player-name")
            yield Label("Shoots (hand)")
            yield Select([("Left (L)", "L"), ("Right (R)", "R")], value="L" if self.initial.hand == "L" else "R",
                         allow_blank=False, id="player-hand", compact=True)
            yield Label("Notes")
            yield TextField(self.initial.notes, placeholder="optional, e.g. U18 team", id="player-notes")
            yield Static("", id="player-error", classes="error-text")
            with Horizontal(classes="buttons"):
                yield Button("Save (ctrl+s)", variant="primary", id="save", compact=True)
                yield Button("Cancel (esc)", id="cancel", compact=True)

    def on_mount(self) -> None:
        self.query_one("#player-name", Input).focus()
        self.mark_clean()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self.action_save()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "save":
            self.action_save()
        else:
            self.action_cancel()

    def show_error(self, text: str) -> None:
        super().show_error(text)
        self.query_one("#player-name", Input).focus()

    def action_save(self) -> None:
        name = self.query_one("#player-name", Input).value.strip()
        if not name:
            self.show_error("Name must not be empty")
            return
        hand = "L" if self.query_one("#player-hand", Select).value == "L" else "R"
        self.submit(PlayerInput(name, hand, self.query_one("#player-notes", Input).value.strip()))


class HelpModal(ModalScreen[None]):
    """Every key binding (built from the bindings themselves), scrollable with the arrow keys,
    page up / down and home / end."""

    BINDINGS = [Binding("escape,q,question_mark,f1", "dismiss_help", "Close"),
                Binding("up", "scroll('up')", "Scroll up", show=False),
                Binding("down", "scroll('down')", "Scroll down", show=False),
                Binding("pageup", "scroll('page_up')", "Page up", show=False),
                Binding("pagedown,space", "scroll('page_down')", "Page down", show=False),
                Binding("home", "scroll('home')", "Top", show=False),
                Binding("end", "scroll('end')", "Bottom", show=False)]

    def __init__(self, rows: Sequence[tuple[str, str, str]], notes: str = "") -> None:
        super().__init__()
        self.rows = list(rows)
        self.notes = notes

    def table(self):
        """One line per binding, grouped by where it works (a Rich table: compact, no rules)."""
        from rich.table import Table
        from rich.text import Text

        t = Table(box=None, show_header=True, header_style="bold", expand=True, padding=(0, 1))
        t.add_column("Key", no_wrap=True, style="bold yellow")
        t.add_column("What", ratio=1)
        where = None
        for key, place, what in self.rows:
            if place != where:
                where = place
                t.add_row(Text(place, style="bold cyan"), "")
            t.add_row(key.replace("`", ""), what)
        return t

    def compose(self) -> ComposeResult:
        from rich.markdown import Markdown as RichMarkdown

        with Vertical(classes="dialog help"):
            yield Static("[b]puckapp — keys[/]", classes="dialog-title")
            with VerticalScroll(id="help-scroll"):
                yield Static(self.table(), id="help-text")
                if self.notes:
                    yield Static(RichMarkdown(self.notes), id="help-notes")
            yield Static("↑ ↓ PgUp PgDn Home End scroll · esc closes", classes="hint")

    def on_mount(self) -> None:
        self.query_one("#help-scroll").focus()

    def action_scroll(self, how: str) -> None:
        box = self.query_one("#help-scroll", VerticalScroll)
        {"up": box.scroll_up, "down": box.scroll_down, "page_up": box.scroll_page_up,
         "page_down": box.scroll_page_down, "home": box.scroll_home, "end": box.scroll_end}[how](animate=False)

    def action_dismiss_help(self) -> None:
        self.dismiss(None)


class ChoiceModal(SavingDialog, GuardedForm, ModalScreen[Any]):
    """A small form of selects and text fields; returns {field id: value} or None (escape).

    fields: (id, label, kind "select"|"text", options for a select / placeholder for text, initial).
    `check(values)` may return an error text, shown in the dialog (what was chosen is kept).
    """

    BINDINGS = [Binding("escape", "cancel", "Cancel"), Binding("ctrl+s", "save", "OK")]

    error_id = "choice-error"

    def __init__(self, title: str, fields: Sequence[tuple[str, str, str, Any, Any]], *, ok: str = "OK",
                 note: str = "", check: Callable[[dict], str | None] | None = None,
                 save: Callable[[dict], Any] | None = None) -> None:
        super().__init__()
        self.save_fn = save
        self.title_text = title
        self.fields = list(fields)
        self.ok = ok
        self.note = note
        self.check = check

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.title_text, classes="dialog-title")
            for fid, label, kind, extra, initial in self.fields:
                yield Label(label)
                if kind == "select":
                    kw = {"value": initial} if initial is not None else {}
                    yield Select(extra, id=fid, compact=True, prompt="choose…", **kw)
                else:
                    yield TextField(initial or "", placeholder=extra or "", id=fid)
            if self.note:
                yield Static(self.note, classes="hint", markup=False)
            yield Static("", id="choice-error", classes="error-text")
            with Horizontal(classes="buttons"):
                yield Button(f"{self.ok} (ctrl+s)", variant="primary", id="ok", compact=True)
                yield Button("Cancel (esc)", id="cancel", compact=True)

    def on_mount(self) -> None:
        first = self.query("Input, Select").first()
        first.focus()
        self.mark_clean()

    def values(self) -> dict[str, Any]:
        out = {}
        for fid, *_ in self.fields:
            w = self.query_one(f"#{fid}")
            v = w.value
            out[fid] = None if v is Select.NULL else (v.strip() if isinstance(v, str) else v)
        return out

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self.action_save()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "ok":
            self.action_save()
        else:
            self.action_cancel()

    def action_save(self) -> None:
        values = self.values()
        problem = self.check(values) if self.check else None
        if problem:
            self.show_error(problem)
            return
        self.submit(values)
