"""Correcting one shot from the TUI (Shots table and shot view): reassign, exclude / include by
hand, delete. Each dialog saves itself and stays open with the error if the store refuses."""

from __future__ import annotations

from collections.abc import Callable

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Label, Static

from puckapp.store import (
    Shot,
    delete_shots,
    exclude_shots,
    include_shots,
    list_players,
    list_sessions,
    move_shots,
)
from puckapp.tui.components.assignment import ShotAssignment
from puckapp.tui.components.modals import ChoiceModal, ConfirmModal, GuardedForm, SavingDialog

Done = Callable[[], None]


class MoveModal(SavingDialog, GuardedForm, ModalScreen[object]):
    """Reassign a shot: session, player, shot type, target (another session or target re-analyses it)."""

    BINDINGS = [Binding("escape", "cancel", "Cancel"), Binding("ctrl+s", "save", "Move")]
    error_id = "move-error"

    def __init__(self, shot: Shot, sessions, players, save) -> None:
        super().__init__()
        self.shot = shot
        self.sessions = sessions
        self.players = players
        self.save_fn = save

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(f"Reassign shot {self.shot.id} ({self.shot.original_name})", classes="dialog-title",
                        markup=False)
            yield ShotAssignment(id="move-assign", remember=False)
            yield Static("A new session or target re-analyses the shot from its stored capture.", classes="hint")
            yield Static("", id="move-error", classes="error-text")
            with Horizontal(classes="buttons"):
                yield Button("Move (ctrl+s)", variant="primary", id="ok", compact=True)
                yield Button("Cancel (esc)", id="cancel", compact=True)

    def on_mount(self) -> None:
        a = self.query_one(ShotAssignment)
        a.set_choices(self.sessions, self.players)
        a.select(session_id=self.shot.session_id, player=self.shot.player, shot_type=self.shot.shot_type,
                 target=self.shot.target)
        self.query_one("#a-player").focus()
        self.call_after_refresh(self.mark_clean)

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "ok":
            self.action_save()
        else:
            self.action_cancel()

    def action_save(self) -> None:
        a = self.query_one(ShotAssignment).value()
        if a.missing:
            self.show_error("Choose the " + ", ".join(a.missing))
            return
        s = self.shot
        change = {k: v for k, v, old in (("player", a.player, s.player), ("session_id", a.session_id, s.session_id),
                                         ("shot_type", a.shot_type, s.shot_type), ("target", a.target, s.target))
                  if v != old}
        if not change:
            self.dismiss(None)
            return
        if "session_id" in change:
            change["target"] = a.target  # the target of the new session, even if it has the same name
        self.submit(change)


def ask_move(screen, shot: Shot, done: Done) -> None:
    app = screen.papp

    def save(change: dict):
        with app.core.fresh() as store:
            return move_shots(store, [shot.id], **change)

    def moved(res) -> None:
        if res is not None:
            app.notify(res.summary, markup=False, timeout=8)
            done()

    def got(choices) -> None:
        app.push_screen(MoveModal(shot, choices[0], choices[1], save), moved)
    app.background(lambda: (app.core.run(list_sessions), app.core.run(list_players)), got, what="reassign")


def ask_exclude(screen, shot: Shot, done: Done) -> None:
    app = screen.papp
    if shot.status == "error":
        app.notify(f"Shot {shot.id} could not be analysed; delete it instead", severity="warning")
        return

    def save(values: dict):
        return app.core.run(exclude_shots, [shot.id], values["reason"])

    def excluded(res) -> None:
        if res:
            app.notify(f"Shot {shot.id} excluded by staff: {res[0].manual_exclusion}", markup=False)
            done()
    app.push_screen(ChoiceModal(
        f"Exclude shot {shot.id} ({shot.original_name}) by hand",
        [("reason", "Reason (kept with the shot; reports count it as excluded by staff)", "text",
          "e.g. stick touched the puck markers", shot.manual_exclusion or "")],
        ok="Exclude", check=lambda v: None if v["reason"] else "Give a reason", save=save), excluded)


def include(screen, shot: Shot, done: Done) -> None:
    app = screen.papp
    if not shot.excluded_by_staff:
        why = ("it was excluded automatically: " + "; ".join(shot.exclusions)) if shot.exclusions else (
            "it is not excluded")
        app.notify(f"Shot {shot.id} is not excluded by staff ({why})", severity="warning", markup=False)
        return
    app.background(lambda: app.core.run(include_shots, [shot.id]),
                   lambda res: (app.notify(f"Shot {shot.id} included again ({res[0].status})", markup=False), done()),
                   what="include shot")


def ask_delete(screen, shot: Shot, done: Done) -> None:
    app = screen.papp

    def answer(yes: bool | None) -> None:
        if yes:
            app.background(lambda: app.core.run(delete_shots, [shot.id]),
                           lambda _: (app.notify(f"Deleted shot {shot.id} ({shot.original_name})", markup=False),
                                      done()), what="delete shot")
    app.push_screen(ConfirmModal(f"Delete shot {shot.id} ({shot.player}, {shot.original_name}) and its stored "
                                 "capture? This cannot be undone (the audit log keeps a record)."), answer)
