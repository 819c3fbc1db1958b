"""Correcting shots from the TUI (the Shots table's marked shots, or the one highlighted, and the
shot view): reassign, exclude / include by hand, delete. Each change is one store transaction for
all the shots; each dialog saves itself and stays open with the error if the store refuses."""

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
from puckapp.tui.text import markup_safe

Done = Callable[[], None]
Shots = Shot | list[Shot]


def _listed(shots: Shots) -> list[Shot]:
    return [shots] if isinstance(shots, Shot) else list(shots)


def upper_first(text: str) -> str:
    """The first letter upper-case, the rest untouched (file names keep their case)."""
    return text[:1].upper() + text[1:]


def shots_label(shots: list[Shot], limit: int = 8) -> str:
    """"shot 12 (02.csv)" for one, "3 shots (12, 13, 15)" for several (ids cut after `limit`)."""
    if len(shots) == 1:
        return f"shot {shots[0].id} ({shots[0].original_name})"
    ids = ", ".join(str(s.id) for s in shots[:limit]) + (", …" if len(shots) > limit else "")
    return f"{len(shots)} shots ({ids})"


_FIELDS = (("session_id", "session"), ("player", "player"), ("shot_type", "shot type"), ("target", "target"))


class MoveModal(SavingDialog, GuardedForm, ModalScreen[object]):
    """Reassign shots: session, player, shot type, target (another session or target re-analyses them).

    With several shots the dialog starts from the first one's assignment, and only what is changed
    in it is applied: a field the shots differ in is kept per shot unless it is changed."""

    BINDINGS = [Binding("escape", "cancel", "Cancel"), Binding("ctrl+s", "save", "Move")]
    error_id = "move-error"

    def __init__(self, shots: Shots, sessions, players, save) -> None:
        super().__init__()
        self.shots = _listed(shots)
        self.shot = self.shots[0]
        self.sessions = sessions
        self.players = players
        self.save_fn = save

    def mixed(self) -> list[str]:
        """The fields the shots differ in (named for people)."""
        return [label for key, label in _FIELDS if len({getattr(s, key) for s in self.shots}) > 1]

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(f"Reassign {shots_label(self.shots)}", classes="dialog-title", markup=False)
            yield ShotAssignment(id="move-assign", remember=False)
            mixed = self.mixed()
            if mixed:
                yield Static(f"The shots differ in {', '.join(mixed)}: each keeps its own unless you change it here.",
                             classes="hint", markup=False)
            yield Static("A new session or target re-analyses a shot from its stored capture.", classes="hint")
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
        s = self.shot  # the dialog started from the first shot's assignment: apply what was changed
        change = {k: v for k, v, old in (("player", a.player, s.player), ("session_id", a.session_id, s.session_id),
                                         ("shot_type", a.shot_type, s.shot_type), ("target", a.target, s.target))
                  if v != old}
        if not change:
            self.dismiss(None)
            return
        if "session_id" in change:
            if "target" in self.mixed() and a.target == s.target:
                change.pop("target", None)  # each shot keeps its target's name, which the new session must have
            else:
                change["target"] = a.target  # the target of the new session, even if it has the same name
        self.submit(change)


def ask_move(screen, shots: Shots, done: Done) -> None:
    app = screen.papp
    shots = _listed(shots)
    ids = [s.id for s in shots]

    def save(change: dict):
        with app.core.fresh() as store:
            return move_shots(store, ids, **change)

    def moved(res) -> None:
        if res is not None:
            app.notify(res.summary, markup=False, timeout=8)
            done()

    def got(choices) -> None:
        app.push_screen(MoveModal(shots, choices[0], choices[1], save), moved)
    app.background(lambda: (app.core.run(list_sessions), app.core.run(list_players)), got, what="reassign")


def ask_exclude(screen, shots: Shots, done: Done) -> None:
    app = screen.papp
    shots = _listed(shots)
    errors = [s for s in shots if s.status == "error"]
    todo = [s for s in shots if s.status != "error"]
    if errors:
        app.notify(f"{upper_first(shots_label(errors))} could not be analysed: delete "
                   f"{'it' if len(errors) == 1 else 'them'} instead" + (
                       f"; the other {len(todo)} can be excluded" if todo else ""),
                   severity="warning", markup=False)
    if not todo:
        return
    ids = [s.id for s in todo]

    def save(values: dict):
        return app.core.run(exclude_shots, ids, values["reason"])

    def excluded(res) -> None:
        if res:
            app.notify(f"{upper_first(shots_label(res))} excluded by staff: {res[0].manual_exclusion}", markup=False)
            done()
    reasons = {s.manual_exclusion or "" for s in todo}
    app.push_screen(ChoiceModal(
        f"Exclude {markup_safe(shots_label(todo))} by hand",
        [("reason", "Reason (kept with the shot; reports count it as excluded by staff)", "text",
          "e.g. stick touched the puck markers", reasons.pop() if len(reasons) == 1 else "")],
        ok="Exclude", check=lambda v: None if v["reason"] else "Give a reason", save=save), excluded)


def include(screen, shots: Shots, done: Done) -> None:
    app = screen.papp
    shots = _listed(shots)
    todo = [s for s in shots if s.excluded_by_staff]
    if len(todo) < len(shots):
        if len(shots) == 1:
            shot = shots[0]
            why = ("it was excluded automatically: " + "; ".join(shot.exclusions)) if shot.exclusions else (
                "it is not excluded")
            app.notify(f"Shot {shot.id} is not excluded by staff ({why})", severity="warning", markup=False)
        else:
            app.notify(f"{len(shots) - len(todo)} of the {len(shots)} marked shots are not excluded by staff"
                       + (f"; including the other {len(todo)}" if todo else ""), severity="warning", markup=False)
    if not todo:
        return
    ids = [s.id for s in todo]

    def included(res) -> None:
        text = (f"Shot {res[0].id} included again ({res[0].status})" if len(res) == 1 else
                f"{len(res)} shots included again: " + ", ".join(f"{r.id} {r.status}" for r in res[:8])
                + (", …" if len(res) > 8 else ""))
        app.notify(text, markup=False)
        done()
    app.background(lambda: app.core.run(include_shots, ids), included, what="include shot")


def ask_delete(screen, shots: Shots, done: Done) -> None:
    app = screen.papp
    shots = _listed(shots)
    ids = [s.id for s in shots]

    def answer(yes: bool | None) -> None:
        if yes:
            app.background(lambda: app.core.run(delete_shots, ids),
                           lambda _: (app.notify(f"Deleted {shots_label(shots)}", markup=False), done()),
                           what="delete shot")
    if len(shots) == 1:
        shot = shots[0]
        question = (f"Delete shot {shot.id} ({shot.player}, {shot.original_name}) and its stored "
                    "capture? This cannot be undone (the audit log keeps a record).")
    else:
        players = sorted({s.player for s in shots})
        question = (f"Delete {shots_label(shots)} of {', '.join(players[:4])}{', …' if len(players) > 4 else ''} "
                    "and their stored captures? This cannot be undone (the audit log keeps a record).")
    app.push_screen(ConfirmModal(question), answer)
