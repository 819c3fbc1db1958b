"""Reports: the Appendix B metrics of a player and session in the app, and the PDF written on demand."""

from __future__ import annotations

import math
from pathlib import Path

from rich.markup import escape
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, DataTable, Footer, Input, Label, Select, Static

from puckapp.store import get_session, list_players, list_sessions
from puckapp.tui.components.nav import NavBar
from puckapp.tui.core import fmt
from puckapp.tui.screens.base import MainScreen

ALL = -1
METRICS = (("Mean left-right distance (cm)", "mean_lr_cm", "+.1f"),
           ("Mean vertical distance (cm)", "mean_vertical_cm", "+.1f"),
           ("Mean radial distance (cm)", "mean_radial_cm", ".1f"),
           ("Grouping size (cm)", "grouping_cm", ".1f"),
           ("Mean shot velocity (m/s)", "mean_speed_mps", ".1f"),
           ("On target (%)", "on_target_pct", ".0f"),
           ("Shots (n)", "n", "d"))
QUADRANTS = (("on target", "on_target"), ("top left", "top_left"), ("top right", "top_right"),
             ("bottom left", "bottom_left"), ("bottom right", "bottom_right"))


def _cells(store, player: str, session_id: int | None):
    from puckapp.report.build import accuracy_cells

    return accuracy_cells(store, player, session_id)


def _write(store, player: str, session_id: int | None, folder: Path):
    from puckapp.report.build import default_report_path, write_player_report

    label = get_session(store, session_id).date if session_id is not None else "all_sessions"
    out = default_report_path(player, label, folder)
    return write_player_report(store, player, session_id, out)


class ReportsScreen(MainScreen):
    MODE = "reports"
    AUTO_FOCUS = "#r-metrics"  # not a select: g and r work at once (keys typed in a field stay text)
    BINDINGS = [Binding("g", "generate", "Generate PDF"), Binding("r", "reload", "Reload")]

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        yield Static("Reports — Appendix B shot accuracy", classes="screen-title")
        with Horizontal(classes="toolbar tall"):
            with Vertical(classes="field"):
                yield Label("Player")
                yield Select([], prompt="choose…", id="r-player", compact=True)
            with Vertical(classes="field"):
                yield Label("Session")
                yield Select([("all sessions", ALL)], prompt="choose a session", id="r-session", value=ALL,
                             allow_blank=False, compact=True)
            with Vertical(classes="field wide"):
                yield Label("PDF folder")
                yield Input(str(self.papp.report_dir), id="r-folder", compact=True)
        with Horizontal(classes="buttons"):
            yield Button("Generate PDF (g)", variant="primary", id="r-generate", compact=True)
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
        p_sel.set_options([(f"{p.name} ({p.hand})", p.name) for p in players])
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
            table.add_column(f"{c.shot_type} {c.target}", key=f"{c.shot_type}-{c.target}")
        for label, key, spec in METRICS:
            table.add_row(label, *(fmt(getattr(c, key), spec) for c in cells))
        for label, key in QUADRANTS:
            table.add_row(f"  {label} (%)", *(fmt((c.quadrants or {}).get(key, math.nan), ".0f") for c in cells))
        n = sum(c.n for c in cells)
        self.query_one("#r-status", Static).update(
            f"{n} analysed shot(s) · quadrants: where the misses went, as seen by the shooter · "
            "[b]g[/] writes the PDF")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "r-generate":
            self.action_generate()

    def action_generate(self) -> None:
        player, session_id = self.selection()
        if player is None:
            self.app.notify("Choose a player first", severity="warning")
            return
        folder = Path(self.query_one("#r-folder", Input).value.strip() or self.papp.report_dir).expanduser()
        self.papp.remember(reports_folder=str(folder.resolve()))  # issue 9: remembered in the data dir
        self.query_one("#r-status", Static).update("Writing the PDF…")
        app = self.papp

        def job():
            with app.core.fresh() as store:
                return _write(store, player, session_id, folder)
        app.background(job, self._written, what="report",
                       on_error=lambda: self.query_one("#r-status", Static).update("[red]No PDF written.[/]"))

    def _written(self, result) -> None:
        self.last_report = result.path
        self.app.notify(f"Report written to {result.path}", markup=False)
        self._fill(result.cells)
        self.query_one("#r-status", Static).update(f"[green]PDF written:[/] {escape(str(result.path))}")
