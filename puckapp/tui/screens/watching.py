"""Watch mode: import each capture landing in a folder and show it on the target face at once.

Each file goes to the assignment shown ("next file → player · type · target · session N") when it
is FIRST SEEN, even while still being written: a later switch never changes it, and a switch while
a file is still settling says which player that file keeps. Every row of the table shows where its
file went. Watch never changes session by itself: when the watched session is deleted (or its
target edited away) watching stops and says why. Files in the folder but not in the store when
watching starts or resumes (the backlog) are offered for import only if they were first seen under
the current assignment (or never seen). The header of every screen shows the watch state; p pauses,
quitting asks.

The last shot is acted on here, one key each: x exclude (quick reasons), a reassign (player list
filtered by typing), i include again; n / b step through the session's shooting order (o sets it);
u shows the players' screen (`puckapp display`) URL for the watched session.
"""

from __future__ import annotations

import threading
from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, Digits, Footer, Input, Label, Select, Static

from puckapp.errors import PuckappError
from puckapp.store import exclude_shots, get_session, get_shot, include_shots, move_shots
from puckapp.store.watch import (
    AssignmentBox,
    FirstSeen,
    FolderWatcher,
    check_settle,
    find_backlog,
    load_first_seen,
    watch_loop,
)
from puckapp.tui.components.assignment import ShotAssignment, model_hint
from puckapp.tui.components.quick import OrderModal, exclude_pick, player_pick, step_player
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
DISPLAY_PORT = 8765  # `puckapp display`'s default port


def display_url(session_id: int, port: int = DISPLAY_PORT) -> str:
    """The players' screen (lane view) of a session, as `puckapp display` serves it by default."""
    return f"http://127.0.0.1:{port}/session/{session_id}"


def orders_for(settings: dict) -> dict[str, list[str]]:
    value = settings.get("shooting_order")
    return value if isinstance(value, dict) else {}


class WatchScreen(MainScreen):
    MODE = "watch"
    AUTO_FOCUS = "#watch-toggle"
    BINDINGS = [Binding("ctrl+r", "toggle", "Start/stop"), Binding("p", "pause", "Pause"),
                Binding("x", "exclude_last", "Exclude"), Binding("a", "reassign_last", "Reassign"),
                Binding("i", "include_last", "Include", show=False),
                Binding("n", "step_player(1)", "Next"), Binding("b", "step_player(-1)", "Prev", show=False),
                Binding("o", "shooting_order", "Order", show=False),
                Binding("u", "display_url", "Players' screen", show=False),
                Binding("r", "reload", "Reload", show=False)]

    def __init__(self) -> None:
        super().__init__()
        self.stop_event: threading.Event | None = None
        self.state = "off"  # off / starting / on / paused
        self.box = AssignmentBox()
        self.marks: list[Mark] = []
        self.mark_key: tuple | None = None  # (session, target) the marks on the face belong to
        self.elsewhere: list[str] = []  # backlog files first seen under another assignment (not offered)
        self.declined: dict[str, tuple[int, int]] = {}  # backlog files staff chose to leave: name -> (size, mtime)
        self.folder: Path | None = None
        self.pause_requested = False  # the watch thread is stopping for a pause, not a stop
        self.seen: dict[str, FirstSeen] = {}  # the folder's files: when first seen, and their assignment
        self.settling: set[str] = set()  # seen in this run, not imported yet
        self.last_shot = None  # the newest shot stored by this screen's watch (Shot)
        self.stopped_why = ""

    def compose(self) -> ComposeResult:
        papp = self.papp
        settle = papp.watch_settle_s or papp.settings.get("watch_settle_s") or 1.0
        yield NavBar(self.MODE)
        yield Static("next file → choose a player, shot type, target and session", id="watch-next")
        with Horizontal(id="watch-top"):
            with Vertical(id="watch-side"):
                with Vertical(id="watch-last-panel"):
                    yield Static("No shot yet: the last one shows here, big.", id="watch-last")
                    with Horizontal(id="watch-digits"):
                        for key, label in (("x", "x cm"), ("z", "z cm"), ("r", "radial cm")):
                            with Vertical(classes="digit-box"):
                                yield Label(label, classes="digit-label")
                                yield Digits("–", id=f"last-{key}")
                with Horizontal(classes="row", id="watch-folder-row"):
                    yield Label("Folder", classes="inline-label")
                    yield TextField(str(papp.folder_for("watch_folder")), placeholder="e.g. /data/exports",
                                    id="watch-folder")
                    yield Label("Settle s", classes="inline-label")
                    yield TextField(f"{float(settle):g}", placeholder="e.g. 1", id="watch-settle")
                yield ShotAssignment(id="watch-assign", inline=True)
                with Horizontal(classes="buttons"):
                    yield Button("Start (ctrl+r)", variant="success", id="watch-toggle", compact=True)
                    yield Button("Pause (p)", id="watch-pause", compact=True, disabled=True)
                    yield Static("", id="watch-model", classes="hint")
                yield Static("Not watching.", id="watch-status")
            with Vertical(id="watch-face-box"):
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
        self._show_next(event.assignment)
        if self.state not in ("on", "paused"):
            return
        new = event.assignment.complete()
        old = self.box.get()
        if new == old:
            return
        self.box.set(new)
        self.papp.watch_label = event.assignment.next_label()
        if new is not None:
            self.papp.watch_session = new.session_id
        if new is None:
            text = (f"[yellow]Choose the {', '.join(event.assignment.missing)}: new files wait until the "
                    "assignment is complete[/]")
        else:
            keeps = self._settling_note()
            text = f"[b]From the next file:[/] {markup_safe(event.assignment.next_label())}" + (
                f" [yellow]({markup_safe(keeps)})[/]" if keeps else "")
            self.app.notify(f"Next file → {event.assignment.next_label()}" + (f" ({keeps})" if keeps else ""),
                            markup=False)
        self._set_status(text)

    def _settling_note(self) -> str:
        """Which player each file still settling keeps ("take_08.tsv keeps Alex Tremblay")."""
        notes = []
        for name in sorted(self.settling):
            fs = self.seen.get(name)
            if fs is not None and fs.assignment is not None:
                notes.append(f"{name}, still settling, keeps {fs.assignment.player}")
        if len(notes) > 3:
            notes = notes[:3] + [f"and {len(notes) - 3} more"]
        return "; ".join(notes)

    def _show_next(self, assignment) -> None:
        text = assignment.next_label() if not assignment.missing else (
            "choose the " + ", ".join(assignment.missing))
        self.query_one("#watch-next", Static).update(f"next file → {markup_safe(text)}")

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

        current = assignment.complete()

        def job():
            with app.core.fresh() as store:
                return find_backlog(store, folder), load_first_seen(store, folder)

        def got(result) -> None:
            backlog, known = result
            self.seen = dict(known)
            sigs = {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in backlog if p.exists()}
            # files first seen under another assignment are never offered as this one: they wait
            elsewhere = [p for p in backlog if known.get(p.name) is not None
                         and known[p.name].assignment not in (None, current)]
            ask = [p for p in backlog if p.name in sigs and self.declined.get(p.name) != sigs[p.name]
                   and p not in elsewhere]
            quiet_skip = [p for p in backlog if p not in ask]
            self.elsewhere = [p.name for p in elsewhere]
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
                f"{assignment.next_label()}? If not, they are left alone and only new files are imported."
                + (f"\n\n{len(elsewhere)} other file(s) first seen under another assignment are not offered "
                   "(import them on the Import screen)." if elsewhere else ""),
                yes="Import them", no="Leave them"), answer)
        app.background(job, got, what="watch", on_error=lambda: setattr(self, "state", "off"))

    def _run(self, folder: Path, settle: float, assignment, skip: list[Path]) -> None:
        stop = threading.Event()
        self.stop_event = stop
        self.pause_requested = False
        self.folder = folder
        self.papp.stop_events.add(stop)
        self.box.set(assignment.complete())
        self.state = "on"
        self.settling = set()
        self.stopped_why = ""
        self._sync_header(assignment.next_label())
        self.papp.watch_session = assignment.session_id
        self.query_one("#watch-toggle", Button).label = "Stop (ctrl+r)"
        pause = self.query_one("#watch-pause", Button)
        pause.label, pause.disabled = "Pause (p)", False
        waiting = (f" {len(self.elsewhere)} file(s) first seen under another assignment wait."
                   if self.elsewhere else "")
        self._set_status(f"[green]Watching {markup_safe(str(folder))}[/], ready after {settle:g} s "
                         f"unchanged.{markup_safe(waiting)}")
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

                def on_seen(known: dict) -> None:
                    app.call_from_thread(self._seen, known)

                return watch_loop(store, folder, self.box, stop, on_outcome, settle_s=settle, poll_s=poll_s,
                                  skip=skip, on_analysing=on_analysing, on_waiting=on_waiting, on_seen=on_seen)
        app.background(job, self._stopped, what="watch", on_error=self._stopped, group="watch")

    def _seen(self, known: dict) -> None:
        new = {n for n in known if n not in self.seen or self.seen[n] != known[n]}
        self.seen = dict(known)
        self.settling |= new
        self.settling &= set(known)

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

    def _stopped(self, why: str | None = None) -> None:
        if self.stop_event is not None:
            self.papp.stop_events.discard(self.stop_event)
        self.stop_event = None
        paused = self.pause_requested and not why
        self.state = "paused" if paused else "off"
        self.papp.watch_state = self.state
        pause = self.query_one("#watch-pause", Button)
        if paused:
            self.query_one("#watch-toggle", Button).label = "Stop (ctrl+r)"
            pause.label, pause.disabled = "Resume (p)", False
            self._set_status("[yellow]Paused.[/] Files landing now are not imported; p resumes and lists them.")
        elif why:
            self.stopped_why = why
            self.state = "off"
            self.papp.watch_label = why
            self.papp.watch_state = "stopped"
            self.query_one("#watch-toggle", Button).label = "Start (ctrl+r)"
            pause.label, pause.disabled = "Pause (p)", True
            self._set_status(f"[red]Watch stopped: {markup_safe(why)}[/]")
            self.app.notify(f"Watch stopped: {why}", severity="error", markup=False, timeout=15)
        else:
            self.papp.watch_label = ""
            self.papp.watch_session = None
            self.query_one("#watch-toggle", Button).label = "Start (ctrl+r)"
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
        name_plain = Path(outcome.file).name
        if outcome.status != "error":
            self.settling.discard(name_plain)
        self.query_one(WatchTable).add_outcome(outcome)
        if self.state == "on":
            self.papp.watch_state = "on"
            self._set_status(f"[green]last:[/] {markup_safe(name_plain)} {outcome.status}"
                             + (f" → {markup_safe(outcome.assignment.player)}" if outcome.assignment else ""))
        last = self.query_one("#watch-last", Static)
        name = markup_safe(name_plain)
        if outcome.status == "error":
            self.app.notify(outcome.message + ("" if outcome.final else " (retried when the file changes)"),
                            title=name_plain, severity="error", markup=False)
            last.update(f"[red]{name}: {markup_safe(outcome.message)}[/]")
            return
        if outcome.status == "duplicate":
            last.update(f"[cyan]{name}: {markup_safe(outcome.message)}[/]")
            return
        if shot is not None:
            self.last_shot = shot
        xz = impact_cm(shot) if shot is not None else None
        if xz is None or target is None:
            last.update(f"[yellow]{name}: {markup_safe(outcome.message)}[/]")
            self._digits(None)
            return
        key = (shot.session_id, shot.target, shot.player)  # the face shows the current player's shots
        if key != self.mark_key:
            self.marks, self.mark_key = [], key
        self.marks.append(Mark(xz[0], xz[1], shot.id, shot.shot_type))
        self._show_last(shot, xz, target)
        self.query_one(TargetFace).show(self.marks, diameter_m=target.diameter_m, height_m=target.height_m,
                                        highlight=shot.id, caption=f"newest: shot {shot.id}")

    def _digits(self, values) -> None:
        for key, v in zip("xzr", values or (None, None, None)):
            self.query_one(f"#last-{key}", Digits).update("–" if v is None else f"{v:+.1f}" if key != "r" else f"{v:.1f}")

    def _show_last(self, shot, xz, target) -> None:
        """The big last-shot panel: who, on target or not, and x / z / radial in big digits."""
        radial = radial_cm(shot)
        launch = shot.launch or {}
        if shot.status == "excluded":
            verdict = f"[b yellow]EXCLUDED[/] {markup_safe(shot.manual_exclusion or '; '.join(shot.exclusions))}"
        elif radial is not None and target is not None and radial <= 50.0 * target.diameter_m:
            verdict = "[b green]ON TARGET[/]"
        else:
            verdict = "[b red]MISSED[/]"
        self.query_one("#watch-last", Static).update(
            f"[b]{markup_safe(shot.player)}[/] · shot {shot.id} · {verdict} · {fmt(launch.get('speed_mps'))} m/s")
        self._digits((xz[0], xz[1], radial))

    def _refresh_last(self) -> None:
        """Re-read the last shot after a correction and show it again."""
        shot = self.last_shot
        if shot is None:
            return
        app = self.papp

        def job():
            s = app.core.run(get_shot, shot.id)
            return s, app.core.run(get_session, s.session_id).target(s.target)

        def got(res) -> None:
            s, target = res
            self.last_shot = s
            xz = impact_cm(s)
            if xz is not None:
                self._show_last(s, xz, target)
        app.background(job, got, what="last shot")

    # ------------------------------------------------------------------ acting on the last shot
    def _need_last(self):
        if self.last_shot is None:
            self.app.notify("No shot stored by this watch yet", severity="warning")
        return self.last_shot

    def action_exclude_last(self) -> None:
        """x: exclude the last shot, with a quick pick of common reasons (or a typed one)."""
        shot = self._need_last()
        if shot is None:
            return
        app = self.papp

        def chosen(reason: str | None) -> None:
            if not reason:
                return
            app.background(lambda: app.core.run(exclude_shots, [shot.id], reason),
                           lambda _: (app.notify(f"Shot {shot.id} ({shot.original_name}) excluded by staff: "
                                                 f"{reason}", markup=False), self._refresh_last()),
                           what="exclude shot")
        app.push_screen(exclude_pick(f"shot {shot.id} ({shot.player})", shot.manual_exclusion), chosen)

    def action_include_last(self) -> None:
        """i: include the last shot again (after a staff exclusion)."""
        shot = self._need_last()
        if shot is None:
            return
        app = self.papp

        def done(res) -> None:
            app.notify(f"Shot {shot.id} included again ({res[0].status})" if res else
                       f"Shot {shot.id} is not excluded by staff", markup=False)
            self._refresh_last()
        app.background(lambda: app.core.run(include_shots, [shot.id]), done, what="include shot")

    def action_reassign_last(self) -> None:
        """a: give the last shot to another player (list filtered by typing)."""
        shot = self._need_last()
        if shot is None:
            return
        app = self.papp
        players = self.query_one(ShotAssignment).players

        def chosen(name: str | None) -> None:
            if not name or name == shot.player:
                return

            def moved(res) -> None:
                app.notify(res.summary, markup=False, timeout=8)
                self._refresh_last()
            app.background(lambda: app.core.run(move_shots, [shot.id], player=name), moved, what="reassign")
        app.push_screen(player_pick(f"Shot {shot.id} ({shot.original_name}) belongs to…", players, shot.player),
                        chosen)

    def _order(self) -> tuple[int | None, list[str]]:
        a = self.query_one(ShotAssignment)
        sid = a.value().session_id
        order = orders_for(self.papp.settings).get(str(sid), []) if sid is not None else []
        order = [p for p in order if p in a.players]
        return sid, order or list(a.players)

    def action_step_player(self, step: int) -> None:
        """n / b: the next / previous player in the session's shooting order."""
        a = self.query_one(ShotAssignment)
        _, order = self._order()
        who = step_player(order, a.value().player, step)
        if who is None:
            self.app.notify("No players: add them on the Players screen", severity="warning")
            return
        a.query_one("#a-player", Select).value = who

    def action_shooting_order(self) -> None:
        """o: set the session's shooting order (n / b follow it)."""
        sid, order = self._order()
        if sid is None:
            self.app.notify("Choose a session first", severity="warning")
            return
        players = self.query_one(ShotAssignment).players
        saved = orders_for(self.papp.settings).get(str(sid), [])

        def chosen(picked: list[str] | None) -> None:
            if picked is None:
                return
            orders = dict(orders_for(self.papp.settings))
            orders[str(sid)] = picked
            self.papp.remember(shooting_order=orders)
            self.app.notify(f"Shooting order of session {sid}: " + (" → ".join(picked) or "the player list"),
                            markup=False)
        self.app.push_screen(OrderModal(sid, players, saved), chosen)

    def action_display_url(self) -> None:
        """u: the players' screen URL of the watched session, and the command that serves it."""
        sid = self.box.get().session_id if self.box.get() else self.query_one(ShotAssignment).value().session_id
        if sid is None:
            self.app.notify("Choose a session first", severity="warning")
            return
        text = (f"Players' screen: {display_url(sid)} — start it with: puckapp display --session {sid} "
                f"--data {self.papp.core.data_dir}")
        self._set_status(markup_safe(text))
        self.app.notify(text, title="players' screen", markup=False, timeout=20)

    def on_unmount(self) -> None:
        self._halt()
