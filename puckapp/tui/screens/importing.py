"""Import: choose capture files, say who shot what, run the import in a worker with a progress bar;
undo the last import."""

from __future__ import annotations

from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, Footer, ProgressBar, Static

from puckapp.store import last_batch, list_players, list_sessions, undo_import
from puckapp.tui.components.assignment import ShotAssignment, model_hint
from puckapp.tui.components.files import FilePicker
from puckapp.tui.components.modals import ConfirmModal
from puckapp.tui.components.nav import NavBar
from puckapp.tui.components.outcomes import OutcomeTable
from puckapp.tui.screens.base import MainScreen


def load_choices(core):
    """Sessions and players for the assignment selects (one locked call each)."""
    return core.run(list_sessions), core.run(list_players)


def import_one(store, path: Path, assignment, batch_id: int | None = None, source: str = "tui") -> "object":
    """import_captures on one file; any failure becomes an error outcome (never raises)."""
    from puckapp.store.importer import ImportOutcome, import_captures

    try:
        out = import_captures(store, [path], session_id=assignment.session_id, player=assignment.player,
                              shot_type=assignment.shot_type, target=assignment.target, batch_id=batch_id,
                              source=source)
        return out[0] if out else ImportOutcome(str(path), "error", None, "not a capture file")
    except Exception as exc:  # noqa: BLE001 - a bad file must never end the import
        msg = str(exc) if type(exc).__name__ == "PuckappError" else f"{type(exc).__name__}: {exc}"
        return ImportOutcome(str(path), "error", None, msg)


def ask_undo(screen, done=None, undone=None) -> None:
    """Show the last import and, once confirmed, delete its shots (Import and Shots screens);
    then done() and undone(shot ids)."""
    app = screen.papp

    def got(batch) -> None:
        if batch is None:
            app.notify("No import to undo", severity="warning")
            return
        ids = ", ".join(map(str, batch.shot_ids))

        def answer(yes: bool | None) -> None:
            if yes:
                app.background(lambda: app.core.run(undo_import, batch.id),
                               lambda b: (app.notify(f"Undid import {b.id}: deleted shot(s) {ids}", markup=False),
                                          done() if done else None,
                                          undone(list(batch.shot_ids)) if undone else None), what="undo import")
        app.push_screen(ConfirmModal(f"Undo the last import ({batch.source}, {batch.started_at}): delete its "
                                     f"{len(batch.shot_ids)} shot(s) {ids}?", yes="Undo import"), answer)
    app.background(lambda: app.core.run(last_batch), got, what="undo import")


class ImportScreen(MainScreen):
    MODE = "import"
    AUTO_FOCUS = "#tree"
    BINDINGS = [Binding("ctrl+r", "run_import", "Import"), Binding("ctrl+z", "undo", "Undo import"),
                Binding("r", "reload", "Reload", show=False)]

    def __init__(self) -> None:
        super().__init__()
        self.running = False

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        yield Static("Import captures", classes="screen-title")
        with Horizontal(id="import-body"):
            yield FilePicker(self.papp.folder_for("import_folder"), id="picker")
            with Vertical(id="import-side"):
                yield ShotAssignment(id="import-assign")
                yield Static("", id="import-model", classes="hint")
                with Horizontal(classes="buttons"):
                    yield Button("Import (ctrl+r)", variant="primary", id="run-import", compact=True)
                    yield ProgressBar(total=1, show_eta=False, id="import-progress")
                yield Static("Choose files, then session, player, shot type and target.", id="import-status")
        yield OutcomeTable(id="import-outcomes")
        yield Footer()

    def reload(self) -> None:
        self.papp.background(lambda: load_choices(self.papp.core), self._choices, what="import")

    def action_reload(self) -> None:
        self.reload()

    def _choices(self, result) -> None:
        sessions, players = result
        self.query_one(ShotAssignment).set_choices(sessions, players)
        if not sessions or not players:
            need = " and ".join(n for n, v in (("a player", players), ("a session", sessions)) if not v)
            self.query_one("#import-status", Static).update(f"[yellow]First add {need} (keys 1 and 2).[/]")

    def on_shot_assignment_changed(self, event: ShotAssignment.Changed) -> None:
        self.query_one("#import-model", Static).update(
            model_hint(event.assignment, self.query_one(ShotAssignment).sessions))

    def on_file_picker_changed(self, event: FilePicker.Changed) -> None:
        if event.paths:
            self.query_one("#import-status", Static).update(f"{len(event.paths)} file(s) chosen; ctrl+r imports.")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "run-import":
            self.action_run_import()

    def action_undo(self) -> None:
        ask_undo(self, undone=self._undone)

    def _undone(self, shot_ids: list[int]) -> None:
        n = self.query_one(OutcomeTable).mark_undone(shot_ids)
        self.query_one("#import-status", Static).update(
            f"Undone: {len(shot_ids)} shot(s) deleted" + (f", {n} row(s) above marked undone." if n else "."))

    def action_run_import(self) -> None:
        if self.running:
            self.app.notify("An import is already running", severity="warning")
            return
        paths = list(self.query_one(FilePicker).paths)
        assignment = self.query_one(ShotAssignment).value()
        if not paths:
            self.app.notify("Choose capture files first (enter on a file, a on a folder)", severity="warning")
            return
        if assignment.missing:
            self.app.notify("Choose the " + ", ".join(assignment.missing), severity="warning")
            return
        self.running = True
        bar = self.query_one("#import-progress", ProgressBar)
        bar.update(total=len(paths), progress=0)
        self.query_one("#import-status", Static).update(f"Importing {len(paths)} file(s)…")
        self.papp.remember(import_folder=str(Path(paths[0]).expanduser().resolve().parent))
        app = self.papp

        def job():
            from puckapp.store.batches import new_batch

            counts = {"ok": 0, "excluded": 0, "error": 0}
            with app.core.fresh() as store:
                batch = new_batch(store, "tui")  # one import, one undo
                for path in paths:
                    outcome = import_one(store, path, assignment, batch)
                    counts[outcome.status] = counts.get(outcome.status, 0) + 1
                    app.call_from_thread(self._one_done, outcome)
            return counts
        app.background(job, self._all_done, what="import", on_error=self._failed)

    def _one_done(self, outcome) -> None:
        self.query_one(OutcomeTable).add_outcome(outcome)
        self.query_one("#import-progress", ProgressBar).advance(1)
        if outcome.status == "error":
            self.app.notify(outcome.message, title=Path(outcome.file).name, severity="error", markup=False)

    def _all_done(self, counts: dict) -> None:
        self.running = False
        text = (f"Done: {counts['ok']} ok, {counts['excluded']} excluded, {counts['error']} error(s). "
                "ctrl+z undoes this import.")
        self.query_one("#import-status", Static).update(text)
        self.app.notify(text, markup=False, severity="warning" if counts["error"] else "information")
        self.query_one(FilePicker).action_clear()

    def _failed(self) -> None:
        self.running = False
        self.query_one("#import-status", Static).update("[red]Import stopped (see the notification).[/]")
