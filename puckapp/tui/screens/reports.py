"""Reports: a player's metrics in the app; the player or staff PDF, a session's summary of every
player on it, and the shot export on demand."""

from __future__ import annotations

import math
from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, DataTable, Footer, Input, Label, Select, Static

from puckapp.store import list_players, list_sessions
from puckapp.tui.components.fields import TextField  # issue 9: no select-all on focus
from puckapp.tui.components.nav import NavBar
from puckapp.tui.core import fmt
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.text import markup_safe

ALL = -1
METRICS = (("Mean left-right distance (cm)", "mean_lr_cm", "+.1f"),
           ("Mean vertical distance (cm)", "mean_vertical_cm", "+.1f"),
           ("Mean radial distance (cm)", "mean_radial_cm", ".1f"),
           ("Grouping size (cm)", "grouping_cm", ".1f"),
           ("Mean shot velocity (m/s)", "mean_speed_mps", ".1f"),
           ("On target (%)", "on_target_pct", ".0f"),
           ("Shots (n)", "n", "d"),
           ("SD left-right (cm)", "sd_lr_cm", ".1f"),
           ("SD vertical (cm)", "sd_vertical_cm", ".1f"),
           ("RMS radial distance (cm)", "rms_radial_cm", ".1f"))
QUADRANTS = (("on target", "on_target"), ("top left", "top_left"), ("top right", "top_right"),
             ("bottom left", "bottom_left"), ("bottom right", "bottom_right"),
             ("missed the net", "missed_net"))
EXPORT_FORMATS = (("CSV", "csv"), ("Parquet", "parquet"), ("JSON", "json"))


def _cells(store, player: str, session_id: int | None):
    from puckapp.report.build import accuracy_cells

    return accuracy_cells(store, player, session_id)


def _write(store, player: str, session_id: int | None, folder: Path, staff: bool = False):
    from puckapp.report.build import write_player_report

    return write_player_report(store, player, session_id, directory=folder, staff=staff)


def _write_summary(store, session_id: int, folder: Path):
    from puckapp.report.build import write_session_report

    return write_session_report(store, session_id, directory=folder)


def _export(store, player: str | None, session_id: int | None, folder: Path, fmt_name: str):
    from puckapp.report.export import default_export_name, shots_frame, write_export
    from puckapp.store import get_player

    who = get_player(store, player) if player is not None else None
    df = shots_frame(store, session_id=session_id, player=who.id if who else None)
    name = default_export_name(who.name if who else None, who.id if who else None, session_id, fmt_name)
    return write_export(df, folder / name, fmt_name), len(df)


class ReportsScreen(MainScreen):
    MODE = "reports"
    AUTO_FOCUS = "#r-metrics"  # not a select: g and r work at once (keys typed in a field stay text)
    BINDINGS = [Binding("g", "generate", "Player PDF"), Binding("s", "staff", "Staff PDF"),
                Binding("u", "summary", "Summary PDF"),
                Binding("e", "export", "Export"), Binding("r", "reload", "Reload", show=False)]

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        yield Static("Reports — shot accuracy for players and staff", classes="screen-title")
        with Horizontal(classes="toolbar tall"):
            with Vertical(classes="field"):
                yield Label("Player")
                yield Select([], prompt="choose…", id="r-player", compact=True)
            with Vertical(classes="field"):
                yield Label("Session")
                yield Select([("all sessions", ALL)], prompt="choose a session", id="r-session", value=ALL,
                             allow_blank=False, compact=True)
            with Vertical(classes="field wide"):
                yield Label("Folder (PDFs and exports)")
                yield TextField(str(self.papp.report_dir), id="r-folder", placeholder="e.g. reports")
        with Horizontal(classes="buttons"):
            yield Button("Player PDF (g)", variant="primary", id="r-generate", compact=True)
            yield Button("Staff PDF (s)", id="r-staff", compact=True)
            yield Button("Summary (u)", id="r-summary", compact=True)
            yield Button("Export (e)", id="r-export", compact=True)
            yield Select(EXPORT_FORMATS, value="csv", allow_blank=False, id="r-format", compact=True)
        yield Static("Choose a player to see the metrics.", id="r-status")
        table = DataTable(id="r-metrics", zebra_stripes=True, cursor_type="row")
        yield table
        yield Footer()

    def reload(self) -> None:
        core = self.papp.core
        self.papp.background(lambda: (core.run(list_players), core.run(list_sessions)), self._choices, what="reports")

    def action_reload(self) -> None:
        self.reload()

    def _choices(self, result) -> None:
        players, sessions = result
        p_sel = self.query_one("#r-player", Select)
        s_sel = self.query_one("#r-session", Select)
        keep_p, keep_s = p_sel.value, s_sel.value
        p_sel.set_options([(markup_safe(f"{p.name} ({p.hand})"), p.name) for p in players])
        s_sel.set_options([("all sessions", ALL)] + [(f"{s.id}: {s.date}", s.id) for s in sessions])
        if keep_p in {p.name for p in players}:
            p_sel.value = keep_p
        if keep_s in {s.id for s in sessions}:
            s_sel.value = keep_s
        self._metrics()

    def selection(self) -> tuple[str | None, int | None]:
        p = self.query_one("#r-player", Select).value
        s = self.query_one("#r-session", Select).value
        return (p if isinstance(p, str) else None), (s if isinstance(s, int) and s != ALL else None)

    def select(self, player: str | None = None, session_id: int | None = None) -> None:
        if player is not None:
            self.query_one("#r-player", Select).value = player
        if session_id is not None:
            self.query_one("#r-session", Select).value = session_id

    def on_select_changed(self, event: Select.Changed) -> None:
        if event.select.id != "r-format":
            self._metrics()

    def _metrics(self) -> None:
        player, session_id = self.selection()
        if player is None:
            return
        self.papp.background(lambda: self.papp.core.run(_cells, player, session_id), self._fill,
                             what="metrics", group="report-metrics", exclusive=True)

    def _fill(self, cells) -> None:
        table = self.query_one("#r-metrics", DataTable)
        table.clear(columns=True)
        if not cells:
            self.query_one("#r-status", Static).update("No analysed shots for this choice yet.")
            return
        table.add_column("metric", key="metric")
        for c in cells:
            table.add_column(markup_safe(f"{c.shot_type} {c.target}"), key=f"{c.shot_type}-{c.target}")
        for label, key, spec in METRICS:
            table.add_row(label, *(fmt(getattr(c, key), spec) for c in cells))
        for label, key in QUADRANTS:
            table.add_row(f"  {label} (%)", *(fmt((c.quadrants or {}).get(key, math.nan), ".0f") for c in cells))
        n = sum(c.n for c in cells)
        self.query_one("#r-status", Static).update(
            f"{n} analysed shot(s) · quadrants: where the misses went, as seen by the shooter · "
            "[b]g[/] player PDF · [b]s[/] staff PDF · [b]u[/] session summary · [b]e[/] export the shots")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "r-generate":
            self.action_generate()
        elif event.button.id == "r-staff":
            self.action_staff()
        elif event.button.id == "r-summary":
            self.action_summary()
        elif event.button.id == "r-export":
            self.action_export()

    def _folder(self) -> Path:
        return Path(self.query_one("#r-folder", Input).value.strip() or self.papp.report_dir).expanduser()

    def action_generate(self, staff: bool = False) -> None:
        player, session_id = self.selection()
        if player is None:
            self.app.notify("Choose a player first", severity="warning")
            return
        folder = self._folder()
        self.papp.remember(reports_folder=str(folder.resolve()))  # issue 9: remembered in the data dir
        self.query_one("#r-status", Static).update("Writing the staff PDF…" if staff else "Writing the PDF…")
        app = self.papp

        def job():
            with app.core.fresh() as store:
                return _write(store, player, session_id, folder, staff)
        app.background(job, self._written, what="report",
                       on_error=lambda: self.query_one("#r-status", Static).update("[red]No PDF written.[/]"))

    def action_staff(self) -> None:
        self.action_generate(staff=True)

    def action_summary(self) -> None:
        """The chosen session's summary of every player on it (no player needs to be chosen)."""
        _, session_id = self.selection()
        if session_id is None:
            self.app.notify("Choose a session for its summary (the summary covers one session)", severity="warning")
            return
        folder = self._folder()
        self.papp.remember(reports_folder=str(folder.resolve()))
        self.query_one("#r-status", Static).update("Writing the session summary…")
        app = self.papp

        def job():
            with app.core.fresh() as store:
                return _write_summary(store, session_id, folder)

        def done(result) -> None:
            self.last_report = result.path
            verb = "replaced" if result.replaced else "written"
            self.app.notify(f"Session summary {verb}: {result.path}", markup=False)
            self.query_one("#r-status", Static).update(
                f"[green]Session summary {verb}:[/] {markup_safe(str(result.path))} · "
                f"{len(result.rows)} player(s), {result.n_shots} analysed shot(s)")
        app.background(job, done, what="session summary",
                       on_error=lambda: self.query_one("#r-status", Static).update("[red]No PDF written.[/]"))

    def _written(self, result) -> None:
        self.last_report = result.path
        kind = "Staff report" if result.staff else "Report"
        verb = "replaced" if result.replaced else "written to"
        self.app.notify(f"{kind} {verb} {result.path}", markup=False)
        if result.message:
            self.app.notify(result.message, severity="warning", markup=False, timeout=8)
        self._fill(result.cells)
        self.query_one("#r-status", Static).update(
            f"[green]{kind} {'replaced' if result.replaced else 'written'}:[/] {markup_safe(str(result.path))}")

    def action_export(self) -> None:
        player, session_id = self.selection()
        fmt_name = self.query_one("#r-format", Select).value
        fmt_name = fmt_name if isinstance(fmt_name, str) else "csv"
        folder = self._folder()
        self.query_one("#r-status", Static).update("Exporting the shots…")
        app = self.papp

        def job():
            with app.core.fresh() as store:
                return _export(store, player, session_id, folder, fmt_name)

        def done(result) -> None:
            path, n = result
            self.last_export = path
            self.app.notify(f"Exported {n} shot(s) to {path}", markup=False)
            self.query_one("#r-status", Static).update(
                f"[green]Exported {n} shot(s):[/] {markup_safe(str(path))}")
        app.background(job, done, what="export",
                       on_error=lambda: self.query_one("#r-status", Static).update("[red]Nothing exported.[/]"))
