"""Watch mode: import each new capture landing in a folder and show it on the target face at once."""

from __future__ import annotations

import threading
from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, Footer, Input, Label, Static

from puckapp.store import get_session, get_shot
from puckapp.tui.components.assignment import ShotAssignment
from puckapp.tui.components.nav import NavBar
from puckapp.tui.components.outcomes import OutcomeTable
from puckapp.tui.components.target_face import Mark, TargetFace
from puckapp.tui.core import fmt, impact_cm, radial_cm
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.screens.importing import import_one, load_choices
from puckapp.tui.text import markup_safe


class WatchScreen(MainScreen):
    MODE = "watch"
    AUTO_FOCUS = "#watch-toggle"
    BINDINGS = [Binding("ctrl+r", "toggle", "Start/stop watching"), Binding("r", "reload", "Reload", show=False)]

    def __init__(self) -> None:
        super().__init__()
        self.stop_event: threading.Event | None = None
        self.marks: list[Mark] = []

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        yield Static("Watch a folder — each new capture is analysed as it lands", classes="screen-title")
        with Horizontal(id="watch-body"):
            with Vertical(id="watch-side"):
                yield Label("Folder to watch")
                yield Input(str(self.papp.start_dir), id="watch-folder", compact=True)
                yield ShotAssignment(id="watch-assign")
                yield Button("Start watching (ctrl+r)", variant="success", id="watch-toggle", compact=True)
                yield Static("Not watching.", id="watch-status")
                yield OutcomeTable(id="watch-outcomes")
            with Vertical(id="watch-face-box"):
                yield Static("", id="watch-last")
                yield TargetFace(id="watch-face")
        yield Footer()

    def reload(self) -> None:
        self.papp.background(lambda: load_choices(self.papp.core), self._choices, what="watch")

    def action_reload(self) -> None:
        self.reload()

    def _choices(self, result) -> None:
        self.query_one(ShotAssignment).set_choices(*result)

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "watch-toggle":
            self.action_toggle()

    @property
    def watching(self) -> bool:
        return self.stop_event is not None

    def action_toggle(self) -> None:
        if self.watching:
            self.stop()
        else:
            self.start()

    def start(self) -> None:
        from puckapp.store.watch import FolderWatcher, watch_folder

        folder = Path(self.query_one("#watch-folder", Input).value.strip()).expanduser()
        assignment = self.query_one(ShotAssignment).value()
        if assignment.missing:
            self.app.notify("Choose the " + ", ".join(assignment.missing), severity="warning")
            return
        try:
            FolderWatcher(folder)  # checks the folder now, so the error shows before the worker starts
        except Exception as exc:  # noqa: BLE001
            self.app.notify(str(exc), severity="error", markup=False)
            return
        stop = threading.Event()
        self.stop_event = stop
        self.papp.stop_events.add(stop)
        self.marks = []
        app = self.papp
        poll_s = app.watch_poll_s
        self._set_status(f"[green]Watching {folder}[/] — new .csv/.c3d/.tsv files are imported as "
                         f"session {assignment.session_id}, {assignment.player}, {assignment.shot_type}, "
                         f"target {assignment.target}.")
        self.query_one("#watch-toggle", Button).label = "Stop watching (ctrl+r)"

        def job():
            with app.core.fresh() as store:
                session = get_session(store, assignment.session_id)
                target = session.target(assignment.target)
                app.call_from_thread(self._face_setup, target)

                def handle(path: Path) -> None:
                    app.call_from_thread(self._set_status, f"[yellow]Analysing {path.name}…[/]")
                    outcome = import_one(store, path, assignment)
                    shot = get_shot(store, outcome.shot_id) if outcome.shot_id is not None else None
                    app.call_from_thread(self._landed, outcome, shot)

                watch_folder(folder, handle, stop, poll_s=poll_s,
                             on_error=lambda exc: app.call_from_thread(
                                 self.app.notify, str(exc), severity="error", markup=False))
        app.background(job, lambda _: self._stopped(), what="watch", on_error=self._stopped)

    def stop(self) -> None:
        if self.stop_event is not None:
            self.stop_event.set()

    def _stopped(self) -> None:
        if self.stop_event is not None:
            self.papp.stop_events.discard(self.stop_event)
        self.stop_event = None
        self.query_one("#watch-toggle", Button).label = "Start watching (ctrl+r)"
        self._set_status("Not watching.")

    def _set_status(self, text: str) -> None:
        self.query_one("#watch-status", Static).update(text)

    def _face_setup(self, target) -> None:
        self.target = target
        self.query_one(TargetFace).show(self.marks, diameter_m=target.diameter_m, height_m=target.height_m)

    def _landed(self, outcome, shot) -> None:
        self.query_one(OutcomeTable).add_outcome(outcome)
        if self.watching:
            self._set_status(f"[green]Watching[/] — last: {Path(outcome.file).name} {outcome.status}")
        last = self.query_one("#watch-last", Static)
        if outcome.status == "error":
            self.app.notify(outcome.message, title=Path(outcome.file).name, severity="error", markup=False)
            last.update(f"[red]{markup_safe(Path(outcome.file).name)}: {markup_safe(outcome.message)}[/]")
            return
        xz = impact_cm(shot) if shot is not None else None
        if xz is None:
            last.update(f"[yellow]{markup_safe(Path(outcome.file).name)}: {markup_safe(outcome.message)}[/]")
            return
        self.marks.append(Mark(xz[0], xz[1], shot.id, shot.shot_type))
        launch = shot.launch or {}
        last.update(f"[b]Shot {shot.id}[/]  x {xz[0]:+.1f} cm  z {xz[1]:+.1f} cm  radial "
                    f"{fmt(radial_cm(shot))} cm  ·  {fmt(launch.get('speed_mps'))} m/s")
        self.query_one(TargetFace).show(self.marks, highlight=shot.id, caption=f"newest: shot {shot.id}")

    def on_unmount(self) -> None:
        self.stop()
