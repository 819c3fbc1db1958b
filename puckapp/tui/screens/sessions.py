"""Sessions: the list with each session's target setup, and the new-session form."""

from __future__ import annotations

from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.widgets import Button, DataTable, Footer, Input, Label, OptionList, Static
from textual.widgets.option_list import Option

from puckapp.store import Session, create_session, list_sessions
from puckapp.tui.components.conditions import AirConditions
from puckapp.tui.components.nav import NavBar
from puckapp.tui.components.target_editor import TargetEditor
from puckapp.tui.components.target_sketch import SketchTarget, TargetSketch
from puckapp.tui.core import fmt
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.text import markup_safe


def describe(s: Session) -> str:
    lines = [f"[b]Session {s.id}[/] {s.date}" + (f" at {markup_safe(s.facility)}" if s.facility else "")]
    if s.temperature_c is not None:
        lines.append(f"air {s.temperature_c:g} °C, {s.humidity_pct:g} % RH, {s.pressure_pa:g} Pa")
    lines.append(f"air density {fmt(s.air_density, '.4f')} kg/m³ · reference marker {markup_safe(s.reference_marker or '–')}"
                 f" · {s.n_shots} shot(s)")
    for t in s.targets:
        c = ", ".join(f"{v:+.2f}" for v in t.offset)
        lines.append(f"  {markup_safe(t.name)}: c = ({c}) m, ⌀ {100 * t.diameter_m:.1f} cm, height {100 * t.height_m:.0f} cm")
    return "\n".join(lines)


def sketch_targets(targets) -> list[SketchTarget]:
    return [SketchTarget(t.name, tuple(t.offset), t.diameter_m) for t in targets]


class SessionsScreen(MainScreen):
    MODE = "sessions"
    BINDINGS = [Binding("n", "new", "New session"), Binding("r", "reload", "Reload")]

    def __init__(self) -> None:
        super().__init__()
        self.sessions: list[Session] = []

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        yield Static("Sessions", classes="screen-title")
        table = DataTable(id="sessions", cursor_type="row", zebra_stripes=True)
        table.add_columns("id", "date", "facility", "ρ kg/m³", "targets", "shots")
        yield table
        with Vertical(id="session-detail"):
            yield Static("No sessions yet: press [b]n[/] to create one.", id="session-info")
            yield TargetSketch(id="session-sketch")
        yield Footer()

    def reload(self) -> None:
        self.papp.background(lambda: self.papp.core.run(list_sessions), self._fill, what="sessions")

    def action_reload(self) -> None:
        self.reload()

    def _fill(self, sessions: list[Session]) -> None:
        self.sessions = sessions
        table = self.query_one("#sessions", DataTable)
        row = table.cursor_row
        table.clear()
        for s in sessions:
            table.add_row(str(s.id), s.date, markup_safe(s.facility), fmt(s.air_density, ".4f"),
                          markup_safe(", ".join(t.name for t in s.targets)), str(s.n_shots), key=str(s.id))
        if sessions:
            table.move_cursor(row=min(row, len(sessions) - 1))
            self._show(sessions[min(max(row, 0), len(sessions) - 1)])
        else:
            self.query_one("#session-info", Static).update("No sessions yet: press [b]n[/] to create one.")
            self.query_one(TargetSketch).show([])

    def _show(self, s: Session) -> None:
        self.query_one("#session-info", Static).update(describe(s))
        self.query_one(TargetSketch).show(sketch_targets(s.targets))

        def job():
            from puckapp.store.importer import session_reference_position
            return self.papp.core.run(session_reference_position, s.id)

        def place(ref) -> None:
            if ref is not None:
                self.query_one(TargetSketch).show(sketch_targets(s.targets), ref)
        self.papp.background(job, place, what="reference marker")

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        if 0 <= event.cursor_row < len(self.sessions):
            self._show(self.sessions[event.cursor_row])

    def action_new(self) -> None:
        def done(session: Session | None) -> None:
            if session is not None:
                self.app.notify(f"Created session {session.id} with targets "
                                + ", ".join(t.name for t in session.targets), markup=False)
                self.reload()
        self.app.push_screen(NewSessionScreen(self.papp.today), done)


class NewSessionScreen(MainScreen):
    """Date, facility, air conditions (density live), reference marker from a sample, targets."""

    BINDINGS = [Binding("ctrl+s", "save", "Save"), Binding("escape", "cancel", "Cancel"),
                Binding("ctrl+l", "load_markers", "Load sample markers")]

    def __init__(self, today: str) -> None:
        super().__init__()
        self.today = today
        self.reference_m: tuple[float, float, float] | None = None
        self._marker_info: dict = {}

    def compose(self) -> ComposeResult:
        yield Static("New session   [dim]ctrl+s save · esc cancel · tab next field[/]", classes="screen-title")
        with VerticalScroll(id="session-form"):
            with Horizontal(classes="row"):
                with Vertical(classes="field"):
                    yield Label("Date YYYY-MM-DD")
                    yield Input(self.today, id="s-date", compact=True)
                with Vertical(classes="field wide"):
                    yield Label("Facility")
                    yield Input(placeholder="e.g. off-ice lab", id="s-facility", compact=True)
            yield AirConditions(id="s-air")
            yield Static("[b]Reference marker[/] — the still marker the targets are measured from (Appendix C)",
                         classes="form-heading")
            with Horizontal(classes="row"):
                with Vertical(classes="field wide"):
                    yield Label("Sample capture (to list its markers, stillest first)")
                    yield Input(placeholder="path of a capture file, then enter or ctrl+l", id="s-sample", compact=True)
                with Vertical(classes="field"):
                    yield Label("Reference marker name")
                    yield Input(placeholder="e.g. REF", id="s-ref", compact=True)
            yield OptionList(id="s-markers", classes="hidden")
            yield Static("[b]Targets[/] — offset c from the reference marker to each target centre, metres "
                         "(+x right, +y toward the target, +z up); ctrl+t adds the row", classes="form-heading")
            yield TargetEditor(id="s-targets")
            yield TargetSketch(id="s-sketch")
            yield Label("Notes")
            yield Input(placeholder="optional", id="s-notes", compact=True)
            with Horizontal(classes="buttons"):
                yield Button("Save session (ctrl+s)", variant="primary", id="s-save", compact=True)
                yield Button("Cancel (esc)", id="s-cancel", compact=True)
        yield Footer()

    def on_mount(self) -> None:
        self.query_one("#s-date", Input).focus()
        self._sketch()

    def _sketch(self) -> None:
        editor = self.query_one(TargetEditor)
        targets = list(editor.targets)
        draft = editor.draft()
        if draft is not None:
            targets.append(draft)
        self.query_one("#s-sketch", TargetSketch).show(sketch_targets(targets), self.reference_m)

    def on_target_editor_changed(self, event: TargetEditor.Changed) -> None:
        self._sketch()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if event.input.id == "s-sample":
            self.action_load_markers()

    def action_load_markers(self) -> None:
        path = self.query_one("#s-sample", Input).value.strip()
        if not path:
            self.app.notify("Type the path of a sample capture first", severity="warning")
            return

        def job():
            from puckapp.store.importer import peek_markers
            return peek_markers(Path(path).expanduser())
        self.papp.background(job, self._markers, what="sample capture")

    def _markers(self, markers) -> None:
        self._marker_info = {m.label: m for m in markers}
        ol = self.query_one("#s-markers", OptionList)
        ol.clear_options()
        for m in markers:
            ol.add_option(Option(markup_safe(f"{m.label:<16} moves {fmt(m.motion_mm, '8.1f')} mm   seen {m.visible_pct:5.1f} %"),
                                 id=m.label))
        ol.remove_class("hidden")
        if markers:
            ol.highlighted = 0
            ol.focus()
            self.app.notify(f"{len(markers)} markers; the stillest is first — enter picks it", markup=False)

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        if event.option_list.id == "s-markers" and event.option.id:
            self.query_one("#s-ref", Input).value = event.option.id
            info = self._marker_info.get(event.option.id)
            if info is not None and info.position_m is not None:
                self.reference_m = info.position_m
                self._sketch()
            event.option_list.add_class("hidden")  # chosen: make room for the targets and the sketch
            self.query_one("#t-name", Input).focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "s-save":
            self.action_save()
        elif event.button.id == "s-cancel":
            self.action_cancel()

    def action_cancel(self) -> None:
        self.dismiss(None)

    def action_save(self) -> None:
        from puckapp.physics import air_density

        editor = self.query_one(TargetEditor)
        targets = list(editor.targets)
        draft = editor.draft()
        if draft is not None:  # a complete row not yet added counts too
            targets.append(draft)
        if not targets:
            self.app.notify("Add at least one target (name and offset c), then save", severity="error")
            self.query_one("#t-name", Input).focus()
            return
        cond = self.query_one(AirConditions).read()
        if cond.error:
            self.app.notify(f"Air conditions: {cond.error}", severity="error", markup=False)
            return
        value = {k: self.query_one(f"#{k}", Input).value.strip() for k in ("s-date", "s-facility", "s-ref", "s-notes")}

        def job():
            return self.papp.core.run(
                create_session, date=value["s-date"], facility=value["s-facility"],
                temperature_c=cond.temperature_c, humidity_pct=cond.humidity_pct, pressure_pa=cond.pressure_pa,
                density_fn=air_density if cond.temperature_c is not None else None,
                reference_marker=value["s-ref"] or None, notes=value["s-notes"], targets=targets)
        self.papp.background(job, self.dismiss, what="new session")
