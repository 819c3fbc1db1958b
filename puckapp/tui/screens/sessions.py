"""Sessions: the list with each session's setup and target sketch; new, edit, copy, delete; enter
opens the session's shots."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.widgets import DataTable, Footer, Static

from puckapp.store import Session, delete_session, effective_density, list_sessions
from puckapp.tui.components.modals import ConfirmModal
from puckapp.tui.components.nav import NavBar
from puckapp.tui.components.target_sketch import TargetSketch
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.screens.session_form import SessionForm, sketch_targets
from puckapp.tui.text import markup_safe

NewSessionScreen = SessionForm  # the name older code and the command palette used


def density_text(s: Session) -> str:
    """The air density the model uses for this session, saying when it is the default."""
    rho, default = effective_density(s)
    return f"{rho:.4f} kg/m³" + (" (default: no air conditions)" if default else "")


def model_text(s: Session, profiles: dict | None = None) -> str:
    """The session's model in markup: its profile with its parameters, or the default model."""
    if s.profile_id is None:
        return "model: default [dim](no profile; e sets one, k calibrates)[/]"
    p = (profiles or {}).get(s.profile_id)
    return "model: profile " + markup_safe(p.summary() if p is not None else f"'{s.profile}'")


def describe(s: Session, profiles: dict | None = None) -> str:
    head = f"[b]Session {s.id}[/] {s.date}" + (f" at {markup_safe(s.facility)}" if s.facility else "")
    lines = [head + f" · {s.n_shots} shot(s) · reference marker {markup_safe(s.reference_marker or '–')}"]
    air = (f"air {s.temperature_c:g} °C, {s.humidity_pct:g} % RH, {s.pressure_pa:g} Pa → "
           if s.temperature_c is not None else "")
    lines.append(f"{air}air density {density_text(s)}")
    lines.append(model_text(s, profiles))
    for t in s.targets:
        c = ", ".join(f"{v:+.2f}" for v in t.offset)
        lines.append(f"  {markup_safe(t.name)}: c = ({c}) m, ⌀ {100 * t.diameter_m:.1f} cm, height {100 * t.height_m:.0f} cm")
    return "\n".join(lines)


def default_session(sessions: list[Session], remembered) -> Session | None:
    """The remembered session if it still exists, else the newest (sessions come newest first)."""
    for s in sessions:
        if s.id == remembered:
            return s
    return sessions[0] if sessions else None


class SessionsScreen(MainScreen):
    MODE = "sessions"
    AUTO_FOCUS = "#sessions"
    BINDINGS = [Binding("enter", "open", "Open its shots"), Binding("n", "new", "New session"),
                Binding("c", "copy", "Copy"), Binding("e", "edit", "Edit"),
                Binding("k", "calibrate", "Calibrate"), Binding("d", "delete", "Delete"),
                Binding("r", "reload", "Reload", show=False)]

    def __init__(self) -> None:
        super().__init__()
        self.sessions: list[Session] = []
        self.profiles: dict = {}  # id -> Profile
        self._filled = False

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        yield Static("Sessions   [dim]enter opens its shots[/]", classes="screen-title")
        table = DataTable(id="sessions", cursor_type="row", zebra_stripes=True)
        table.add_columns("id", "date", "shots", "model", "ρ kg/m³", "targets", "facility")
        yield table
        with Horizontal(id="session-detail"):
            yield Static("No sessions yet: press [b]n[/] to create one.", id="session-info")
            yield TargetSketch(id="session-sketch")
        yield Footer()

    def reload(self) -> None:
        from puckapp.store.profiles import list_profiles

        self.papp.background(lambda: (self.papp.core.run(list_sessions), self.papp.core.run(list_profiles)),
                             self._fill, what="sessions")

    def action_reload(self) -> None:
        self.reload()

    def _fill(self, result) -> None:
        sessions, profiles = result
        self.profiles = {p.id: p for p in profiles}
        self.sessions = sessions
        table = self.query_one("#sessions", DataTable)
        row = table.cursor_row
        if not self._filled:  # first time: the remembered session, else the newest
            first = default_session(sessions, self.papp.settings.get("last_session"))
            row = sessions.index(first) if first is not None else 0
            self._filled = True
        table.clear()
        for s in sessions:
            rho, default = effective_density(s)
            table.add_row(str(s.id), s.date, str(s.n_shots), markup_safe(s.profile or "default"),
                          f"{rho:.4f}" + ("*" if default else ""), markup_safe(", ".join(t.name for t in s.targets)),
                          markup_safe(s.facility), key=str(s.id))
        if sessions:
            row = min(max(row, 0), len(sessions) - 1)
            table.move_cursor(row=row)
            self._show(sessions[row])
        else:
            self.query_one("#session-info", Static).update("No sessions yet: press [b]n[/] to create one.")
            self.query_one(TargetSketch).show([])

    def _show(self, s: Session) -> None:
        self.query_one("#session-info", Static).update(describe(s, self.profiles))
        self.query_one(TargetSketch).show(sketch_targets(s.targets))

        def job():
            from puckapp.store.importer import session_reference_position
            return self.papp.core.run(session_reference_position, s.id)

        def place(ref) -> None:
            if ref is not None:
                self.query_one(TargetSketch).show(sketch_targets(s.targets), ref)
        self.papp.background(job, place, what="reference marker", group="session-ref", exclusive=True)

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        if 0 <= event.cursor_row < len(self.sessions):
            self._show(self.sessions[event.cursor_row])

    def selected(self) -> Session | None:
        table = self.query_one("#sessions", DataTable)
        if not self.sessions or table.row_count == 0:
            return None
        return self.sessions[min(table.cursor_row, len(self.sessions) - 1)]

    async def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        await self.action_open()

    async def action_open(self) -> None:
        s = self.selected()
        if s is None:
            return
        self.papp.remember(last_session=s.id)
        await self.papp.switch_mode("shots")
        screen = self.papp.screen
        if hasattr(screen, "show_session"):
            screen.show_session(s.id)

    def _created(self, session: Session | None) -> None:
        if session is None:
            return
        self.app.notify(f"Created session {session.id} with targets "
                        + ", ".join(t.name for t in session.targets), markup=False)
        self.papp.remember(last_session=session.id)  # the new session is the default from now on
        self._filled = False
        self.reload()

    def _profiles(self) -> list:
        return sorted(self.profiles.values(), key=lambda p: p.name.casefold())

    def action_new(self) -> None:
        self.app.push_screen(SessionForm(self.papp.today, profiles=self._profiles()), self._created)

    def action_copy(self) -> None:
        s = self.selected()
        if s is None:
            self.app.notify("No session to copy: press n for a new one", severity="warning")
            return
        self.app.push_screen(SessionForm(self.papp.today, like=s, profiles=self._profiles()), self._created)

    def action_calibrate(self) -> None:
        """Calibrate the model to validation shots, starting from the highlighted session."""
        from puckapp.tui.screens.calibrate import CalibrateScreen

        s = self.selected()
        self.app.push_screen(CalibrateScreen({s.id} if s is not None else set()), lambda _: self.reload())

    def action_edit(self) -> None:
        s = self.selected()
        if s is None:
            self.app.notify("No session selected", severity="warning")
            return

        def job():
            from puckapp.store.importer import session_reference_position

            from puckapp.store.sessions import shots_per_target

            return self.papp.core.run(shots_per_target, s.id), self.papp.core.run(session_reference_position, s.id)

        def open_form(result) -> None:
            shots_at, ref = result

            def saved(res) -> None:
                if res is None:
                    return
                if not res.changed:
                    self.app.notify(f"Session {s.id}: nothing changed", markup=False)
                else:
                    model = (f"the model profile '{res.session.profile}'" if res.session.profile
                             else "the default model")
                    how = (f"Re-analysed {res.reanalysed} shot(s) with {model}." if res.profile_changed else
                           f"Re-analysed {res.reanalysed} shot(s) with the new setup." if res.reanalysed
                           else "No shot's prediction changed.")
                    self.app.notify(f"Saved session {s.id}: " + "; ".join(res.changed) + ". " + how,
                                    markup=False, timeout=10)
                self.reload()
            self.app.push_screen(SessionForm(self.papp.today, session=s, shots_at=shots_at, reference_m=ref,
                                             profiles=self._profiles()), saved)
        self.papp.background(job, open_form, what="edit session")

    def action_delete(self) -> None:
        s = self.selected()
        if s is None:
            self.app.notify("No session selected", severity="warning")
            return
        extra = f" and its {s.n_shots} shot(s)" if s.n_shots else ""

        def done(yes: bool | None) -> None:
            if yes:
                self.papp.background(lambda: self.papp.core.run(delete_session, s.id, force=True),
                                     lambda n: (self.app.notify(f"Deleted session {s.id}{extra}", markup=False),
                                                self.reload()), what="delete session")
        self.app.push_screen(ConfirmModal(f"Delete session {s.id} ({s.date}){extra}? This cannot be undone."),
                             done)
