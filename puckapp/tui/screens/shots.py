"""Shots: one session's table, and the view of one shot (trajectory side/top, target face)."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.widgets import DataTable, Footer, Label, Select, Static

from puckapp.store import Session, Shot, get_session, get_shot, list_sessions, list_shots
from puckapp.tui.components.nav import NavBar
from puckapp.tui.components.outcomes import STATUS_STYLE
from puckapp.tui.components.target_face import Mark, TargetFace
from puckapp.tui.components.trajectory import TrajectoryView
from puckapp.tui.core import fmt, impact_cm, radial_cm, shot_flight
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.text import markup_safe

COLUMNS = ("id", "player", "shot", "status", "m/s", "rev/s", "AoA°", "x cm", "z cm", "r cm")


def shot_row(s: Shot) -> tuple:
    launch = s.launch or {}
    xz = impact_cm(s)
    status = Text(s.status, style=STATUS_STYLE.get(s.status, ""))
    return (str(s.id), markup_safe(s.player), markup_safe(f"{s.shot_type}/{s.target}"), status, fmt(launch.get("speed_mps")),
            fmt(launch.get("spin_rps")), fmt(launch.get("aoa_deg")), fmt(xz[0] if xz else None),
            fmt(xz[1] if xz else None), fmt(radial_cm(s)))


class ShotsScreen(MainScreen):
    MODE = "shots"
    AUTO_FOCUS = "#shots"
    BINDINGS = [Binding("enter", "open", "Open shot", show=True, priority=False), Binding("r", "reload", "Reload")]

    def __init__(self) -> None:
        super().__init__()
        self.shots: list[Shot] = []
        self.session_id: int | None = None

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        with Horizontal(classes="toolbar"):
            yield Label("Shots of session ", classes="toolbar-label")
            yield Select([], prompt="choose a session", id="shots-session", compact=True)
        table = DataTable(id="shots", cursor_type="row", zebra_stripes=True)
        table.add_columns(*COLUMNS)
        yield table
        yield Static("", id="shots-summary", classes="hint")
        yield Static("speed m/s · spin rev/s · angle of attack ° · impact x (right +), z (up +) and radial r, "
                     "cm from the target centre", classes="hint")
        yield Footer()

    def reload(self) -> None:
        self.papp.background(lambda: self.papp.core.run(list_sessions), self._sessions, what="shots")

    def action_reload(self) -> None:
        self.reload()

    def _sessions(self, sessions: list[Session]) -> None:
        sel = self.query_one("#shots-session", Select)
        keep = sel.value
        sel.set_options([(markup_safe(f"{s.id}: {s.date} {s.facility} ({s.n_shots} shots)".strip()), s.id) for s in sessions])
        ids = [s.id for s in sessions]
        if keep in ids:
            sel.value = keep
        elif ids:
            sel.value = ids[-1]  # the newest session
        if not ids:
            self.query_one("#shots-summary", Static).update("No sessions yet: create one on Sessions (2).")
        self.load_shots()

    def show_session(self, session_id: int) -> None:
        self.query_one("#shots-session", Select).value = session_id

    def on_select_changed(self, event: Select.Changed) -> None:
        self.load_shots()

    def load_shots(self) -> None:
        sid = self.query_one("#shots-session", Select).value
        if not isinstance(sid, int):
            return
        self.session_id = sid
        self.papp.background(lambda: self.papp.core.run(list_shots, sid), self._fill, what="shots",
                             group="shots-load", exclusive=True)

    def _fill(self, shots: list[Shot]) -> None:
        self.shots = shots
        table = self.query_one("#shots", DataTable)
        row = table.cursor_row
        table.clear()
        for s in shots:
            table.add_row(*shot_row(s), key=str(s.id))
        if shots:
            table.move_cursor(row=min(max(row, 0), len(shots) - 1))
        n_ok = sum(s.status == "ok" for s in shots)
        self.query_one("#shots-summary", Static).update(
            f"{len(shots)} shot(s), {n_ok} ok · enter opens a shot" if shots
            else "No shots in this session yet: import captures (3) or watch a folder (4).")

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        if 0 <= event.cursor_row < len(self.shots):
            s = self.shots[event.cursor_row]
            why = ("excluded: " + "; ".join(s.exclusions)) if s.exclusions else f"{s.status}"
            self.query_one("#shots-summary", Static).update(
                f"{len(self.shots)} shot(s) · shot {s.id} ({markup_safe(s.original_name)}) {markup_safe(why)} · enter opens it")

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        self.action_open()

    def action_open(self) -> None:
        table = self.query_one("#shots", DataTable)
        if not self.shots or table.row_count == 0:
            return
        shot = self.shots[min(table.cursor_row, len(self.shots) - 1)]
        self.app.push_screen(ShotScreen(shot.id))


def load_shot_view(core, shot_id: int):
    """The shot, its session, the other ok shots at its target, and its flown trajectory."""
    shot = core.run(get_shot, shot_id)
    session = core.run(get_session, shot.session_id)
    others = [s for s in core.run(list_shots, shot.session_id)
              if s.target == shot.target and s.player == shot.player and s.status == "ok"]
    flight = shot_flight(shot, session.air_density) if shot.status == "ok" else None
    return shot, session, others, flight


class ShotScreen(MainScreen):
    """One shot: numbers, trajectory (side and top), and the target face with the player's other shots."""

    BINDINGS = [Binding("escape,backspace", "back", "Back")]

    def __init__(self, shot_id: int) -> None:
        super().__init__()
        self.shot_id = shot_id

    def compose(self) -> ComposeResult:
        yield Static(f"Shot {self.shot_id}   [dim]esc back[/]", classes="screen-title", id="shot-title")
        yield Static("loading…", id="shot-info")
        with Horizontal(id="shot-body"):
            yield TrajectoryView(id="shot-trajectory")
            yield TargetFace(id="shot-face")
        yield Footer()

    def on_mount(self) -> None:
        self.papp.background(lambda: load_shot_view(self.papp.core, self.shot_id), self._show, what="shot")

    def reload(self) -> None:
        pass

    def action_back(self) -> None:
        self.dismiss(None)

    def _show(self, result) -> None:
        shot, session, others, flight = result
        launch = shot.launch or {}
        target = next((t for t in session.targets if t.name == shot.target), None)
        xz = impact_cm(shot)
        pred = shot.prediction or {}
        lines = [f"[b]{markup_safe(shot.player)}[/] · {shot.shot_type} · target {markup_safe(shot.target)} · "
                 f"session {session.id} ({session.date}) · {markup_safe(shot.original_name)}",
                 f"launch {fmt(launch.get('speed_mps'))} m/s, spin {fmt(launch.get('spin_rps'))} rev/s, "
                 f"AoA {fmt(launch.get('aoa_deg'))}°, elevation {fmt(launch.get('elevation_deg'))}°, "
                 f"azimuth {fmt(launch.get('azimuth_deg'))}°"]
        if xz is not None:
            lines.append(f"impact x {xz[0]:+.1f} cm, z {xz[1]:+.1f} cm, radial {fmt(radial_cm(shot))} cm, "
                         f"flight {fmt(pred.get('time_s'), '.3f')} s"
                         + (" [red](hit the ice first)[/]" if pred.get("hit_ice") else ""))
        style = STATUS_STYLE.get(shot.status, "")
        status = f"[{style}]{shot.status}[/]" if style else shot.status
        lines.append(f"status {status}" + (": " + markup_safe("; ".join(shot.exclusions)) if shot.exclusions else ""))
        if shot.measured and shot.measured.get("x_cm") is not None:
            m = shot.measured
            lines.append(f"measured x {m['x_cm']:+.1f} cm, z {m['z_cm']:+.1f} cm")
        self.query_one("#shot-info", Static).update("\n".join(lines))
        traj = self.query_one(TrajectoryView)
        centre = pred.get("target_centre_m")
        if flight is not None and flight.trajectory is not None:
            traj.show(flight.trajectory.obs.position, centre, target.diameter_m / 2 if target else None)
        else:
            traj.show(None, message="no trajectory: " + ("the shot was not analysed" if shot.status != "ok"
                                                         else "no launch state stored"))
        marks = [Mark(*impact_cm(s), s.id, s.shot_type) for s in others if impact_cm(s) is not None]
        face = self.query_one(TargetFace)
        face.show(marks, diameter_m=target.diameter_m if target else None, height_m=target.height_m if target else None,
                  highlight=shot.id, caption=f"shot {shot.id} highlighted, {shot.player}'s others at {shot.target}")
