"""Watch mode: import each capture landing in a folder and show it on the target face at once.

Each file goes to the assignment shown when it arrives: a change while watching applies from the
next file, the screen says so, and every row of the table shows where its file went. Files that are
in the folder but not in the store when watching starts or resumes (the backlog) are listed and
offered for import. The header of every screen shows the watch state; p pauses, quitting asks.
"""

from __future__ import annotations

import threading
from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, Footer, Input, Label, Static

from puckapp.capture.formats import suffixes
from puckapp.errors import PuckappError
from puckapp.store import get_session, get_shot
from puckapp.store.watch import AssignmentBox, FolderWatcher, check_settle, find_backlog, watch_loop
from puckapp.tui.components.assignment import ShotAssignment, model_hint
from puckapp.tui.components.fields import TextField
from puckapp.tui.components.modals import ConfirmModal
from puckapp.tui.components.nav import NavBar
from puckapp.tui.components.outcomes import WatchTable
from puckapp.tui.components.target_face import Mark, TargetFace
from puckapp.tui.core import fmt, impact_cm, radial_cm
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.screens.importing import load_choices
from puckapp.tui.text import markup_safe

BACKLOG_SHOWN = 8


class WatchScreen(MainScreen):
    MODE = "watch"
    AUTO_FOCUS = "#watch-toggle"
    BINDINGS = [Binding("ctrl+r", "toggle", "Start/stop watching"), Binding("p", "pause", "Pause/resume"),
                Binding("r", "reload", "Reload", show=False)]

    def __init__(self) -> None:
        super().__init__()
        self.stop_event: threading.Event | None = None
        self.state = "off"  # off / starting / on / paused
        self.box = AssignmentBox()
        self.marks: list[Mark] = []
        self.mark_key: tuple | None = None  # (session, target) the marks on the face belong to
        self.declined: dict[str, tuple[int, int]] = {}  # backlog files staff chose to leave: name -> (size, mtime)
        self.folder: Path | None = None
        self.pause_requested = False  # the watch thread is stopping for a pause, not a stop

    def compose(self) -> ComposeResult:
        papp = self.papp
        settle = papp.watch_settle_s or papp.settings.get("watch_settle_s") or 1.0
        yield NavBar(self.MODE)
        yield Static("Watch a folder — each new capture is analysed as it lands", classes="screen-title")
        with Horizontal(id="watch-top"):
            with Vertical(id="watch-side"):
                with Horizontal(classes="row"):
                    with Vertical(classes="field wide"):
                        yield Label("Folder to watch")
                        yield TextField(str(papp.folder_for("watch_folder")), placeholder="e.g. /data/exports",
                                        id="watch-folder")
                    with Vertical(classes="field", id="watch-settle-box"):
                        yield Label("Settle s")
                        yield TextField(f"{float(settle):g}", placeholder="e.g. 1", id="watch-settle")
                yield ShotAssignment(id="watch-assign")
                yield Static("", id="watch-model", classes="hint")
                with Horizontal(classes="buttons"):
                    yield Button("Start watching (ctrl+r)", variant="success", id="watch-toggle", compact=True)
                    yield Button("Pause (p)", id="watch-pause", compact=True, disabled=True)
                yield Static("Not watching.", id="watch-status")
            with Vertical(id="watch-face-box"):
                yield Static("", id="watch-last")
                yield TargetFace(id="watch-face")
        yield WatchTable(id="watch-outcomes")
        yield Footer()

    # ------------------------------------------------------------------ choices
    def reload(self) -> None:
        self.papp.background(lambda: load_choices(self.papp.core), self._choices, what="watch")

    def action_reload(self) -> None:
        self.reload()

    def _choices(self, result) -> None:
        self.query_one(ShotAssignment).set_choices(*result)

    def on_shot_assignment_changed(self, event: ShotAssignment.Changed) -> None:
        self.query_one("#watch-model", Static).update(
            model_hint(event.assignment, self.query_one(ShotAssignment).sessions))
        if self.state not in ("on", "paused"):
            return
        new = event.assignment.complete()
        old = self.box.get()
        if new == old:
            return
        self.box.set(new)
        self.papp.watch_label = event.assignment.label()
        if new is None:
            text = (f"[yellow]Choose the {', '.join(event.assignment.missing)}: new files wait until the "
                    "assignment is complete[/]")
        else:
            text = f"[b]From the next file:[/] {markup_safe(new.label())}, session {new.session_id}"
            self.app.notify(f"From the next file: {new.label()} (session {new.session_id})", markup=False)
        self._set_status(text)

    # ------------------------------------------------------------------ start / stop / pause
    @property
    def watching(self) -> bool:
        return self.state == "on"

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "watch-toggle":
            self.action_toggle()
        elif event.button.id == "watch-pause":
            self.action_pause()

    def action_toggle(self) -> None:
        if self.state in ("on", "paused"):
            self.stop()
        elif self.state == "off":
            self.start()

    def action_pause(self) -> None:
        if self.state == "on":
            self.pause_requested = True
            self._halt()
        elif self.state == "paused":
            self.start()
        else:
            self.app.notify("Not watching: ctrl+r starts", severity="warning")

    def _inputs(self):
        folder = Path(self.query_one("#watch-folder", Input).value.strip()).expanduser()
        settle = check_settle(self.query_one("#watch-settle", Input).value.strip().replace(",", ".") or 1)
        FolderWatcher(folder, settle_s=settle)  # the folder exists and can be read
        return folder, settle

    def start(self) -> None:
        assignment = self.query_one(ShotAssignment).value()
        if assignment.missing:
            self.app.notify("Choose the " + ", ".join(assignment.missing), severity="warning")
            return
        try:
            folder, settle = self._inputs()
        except PuckappError as exc:
            self.app.notify(str(exc), severity="error", markup=False)
            return
        self.state = "starting"
        self.papp.remember(watch_folder=str(folder.resolve()), watch_settle_s=settle)
        app = self.papp

        def job():
            with app.core.fresh() as store:
                return find_backlog(store, folder)

        def got(backlog: list[Path]) -> None:
            sigs = {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in backlog if p.exists()}
            ask = [p for p in backlog if p.name in sigs and self.declined.get(p.name) != sigs[p.name]]
            quiet_skip = [p for p in backlog if p not in ask]
            if not ask:
                self._run(folder, settle, assignment, quiet_skip)
                return
            names = ", ".join(p.name for p in ask[:BACKLOG_SHOWN]) + (
                f" and {len(ask) - BACKLOG_SHOWN} more" if len(ask) > BACKLOG_SHOWN else "")

            def answer(yes: bool | None) -> None:
                if yes:
                    self._run(folder, settle, assignment, quiet_skip)
                else:
                    self.declined.update({p.name: sigs[p.name] for p in ask})
                    self._run(folder, settle, assignment, backlog)
            app.push_screen(ConfirmModal(
                f"{len(ask)} capture file(s) in {folder} are not imported yet: {names}.\n\nImport them now as "
                f"{assignment.label()} (session {assignment.session_id})? If not, they are left alone and "
                "only new files are imported.", yes="Import them", no="Leave them"), answer)
        app.background(job, got, what="watch", on_error=lambda: setattr(self, "state", "off"))

    def _run(self, folder: Path, settle: float, assignment, skip: list[Path]) -> None:
        stop = threading.Event()
        self.stop_event = stop
        self.pause_requested = False
        self.folder = folder
        self.papp.stop_events.add(stop)
        self.box.set(assignment.complete())
        self.state = "on"
        self._sync_header(assignment.label())
        self.query_one("#watch-toggle", Button).label = "Stop watching (ctrl+r)"
        pause = self.query_one("#watch-pause", Button)
        pause.label, pause.disabled = "Pause (p)", False
        self._set_status(f"[green]Watching {markup_safe(str(folder))}[/] — new {'/'.join(suffixes())} files go to "
                         f"{markup_safe(assignment.label())}, session {assignment.session_id}; ready after "
                         f"{settle:g} s unchanged.")
        app = self.papp
        poll_s = app.watch_poll_s

        def job():
            with app.core.fresh() as store:
                def on_outcome(o) -> None:
                    shot = target = None
                    if o.shot_id is not None and o.status in ("ok", "excluded"):
                        try:
                            shot = get_shot(store, o.shot_id)
                            target = get_session(store, shot.session_id).target(shot.target)
                        except PuckappError:
                            shot = None
                    app.call_from_thread(self._landed, o, shot, target)

                def on_analysing(path: Path, a) -> None:
                    app.call_from_thread(self._set_status, f"[yellow]Analysing {markup_safe(path.name)} as "
                                                           f"{markup_safe(a.label())}…[/]")

                def on_waiting(names: list[str], why: str) -> None:
                    app.call_from_thread(self._waiting, names, why)

                watch_loop(store, folder, self.box, stop, on_outcome, settle_s=settle, poll_s=poll_s, skip=skip,
                           on_analysing=on_analysing, on_waiting=on_waiting)
        app.background(job, lambda _: self._stopped(), what="watch", on_error=self._stopped, group="watch")

    def _halt(self) -> None:
        if self.stop_event is not None:
            self.stop_event.set()

    def stop(self) -> None:
        self.pause_requested = False
        if self.state == "paused":
            self.state = "off"
            self._stopped()
            return
        self._halt()

    def _stopped(self) -> None:
        if self.stop_event is not None:
            self.papp.stop_events.discard(self.stop_event)
        self.stop_event = None
        paused = self.pause_requested
        self.state = "paused" if paused else "off"
        self.papp.watch_state = self.state
        pause = self.query_one("#watch-pause", Button)
        if paused:
            self.query_one("#watch-toggle", Button).label = "Stop watching (ctrl+r)"
            pause.label, pause.disabled = "Resume (p)", False
            self._set_status("[yellow]Paused.[/] Files landing now are not imported; p resumes and lists them.")
        else:
            self.papp.watch_label = ""
            self.query_one("#watch-toggle", Button).label = "Start watching (ctrl+r)"
            pause.label, pause.disabled = "Pause (p)", True
            self._set_status("Not watching.")

    def _sync_header(self, label: str) -> None:
        self.papp.watch_label = label
        self.papp.watch_state = "on"

    # ------------------------------------------------------------------ outcomes
    def _set_status(self, text: str) -> None:
        self.query_one("#watch-status", Static).update(text)

    def _waiting(self, names: list[str], why: str) -> None:
        if self.state != "on":
            return
        self.papp.watch_state = "waiting"
        self._set_status(f"[yellow]{len(names)} file(s) wait ({markup_safe(', '.join(names[:3]))}"
                         f"{'…' if len(names) > 3 else ''}): {markup_safe(why)}[/]")

    def _landed(self, outcome, shot, target) -> None:
        self.query_one(WatchTable).add_outcome(outcome)
        if self.state == "on":
            self.papp.watch_state = "on"
            self._set_status(f"[green]Watching[/] — last: {markup_safe(Path(outcome.file).name)} {outcome.status}"
                             + (f" → {markup_safe(outcome.assignment.label())}" if outcome.assignment else ""))
        last = self.query_one("#watch-last", Static)
        name = markup_safe(Path(outcome.file).name)
        if outcome.status == "error":
            self.app.notify(outcome.message + ("" if outcome.final else " (retried when the file changes)"),
                            title=Path(outcome.file).name, severity="error", markup=False)
            last.update(f"[red]{name}: {markup_safe(outcome.message)}[/]")
            return
        if outcome.status == "duplicate":
            last.update(f"[cyan]{name}: {markup_safe(outcome.message)}[/]")
            return
        xz = impact_cm(shot) if shot is not None else None
        if xz is None or target is None:
            last.update(f"[yellow]{name}: {markup_safe(outcome.message)}[/]")
            return
        key = (shot.session_id, shot.target, shot.player)  # the face shows the current player's shots
        if key != self.mark_key:
            self.marks, self.mark_key = [], key
        self.marks.append(Mark(xz[0], xz[1], shot.id, shot.shot_type))
        launch = shot.launch or {}
        last.update(f"[b]Shot {shot.id}[/] {markup_safe(shot.player)} · {shot.shot_type} · {markup_safe(shot.target)}  "
                    f"x {xz[0]:+.1f} cm  z {xz[1]:+.1f} cm  radial {fmt(radial_cm(shot))} cm  ·  "
                    f"{fmt(launch.get('speed_mps'))} m/s")
        self.query_one(TargetFace).show(self.marks, diameter_m=target.diameter_m, height_m=target.height_m,
                                        highlight=shot.id, caption=f"newest: shot {shot.id}")

    def on_unmount(self) -> None:
        self._halt()
