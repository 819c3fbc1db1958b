"""Shots: one session's table (filter by player, shot type, target, status; sort by any column; the
reason a shot is not counted; file names in full where the width allows), and the view of one shot
(trajectory side/top, target face) where it can be reassigned, excluded / included and deleted."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.widgets import DataTable, Footer, Label, Select, Static

from puckapp.store import Session, Shot, get_session, get_shot, list_sessions, list_shots
from puckapp.store.players import name_sort_key
from puckapp.tui.components.fit_table import Col, FitTable
from puckapp.tui.components.nav import NavBar, TitleBar
from puckapp.tui.components.outcomes import STATUS_STYLE
from puckapp.tui.components.target_face import Mark, Sigma, TargetFace
from puckapp.tui.components.trajectory import TrajectoryView
from puckapp.tui.core import fmt, impact_cm, radial_cm, shot_flight
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.screens.importing import ask_undo
from puckapp.tui.screens.sessions import default_session
from puckapp.tui.screens.shot_actions import ask_delete, ask_exclude, ask_move, include
from puckapp.tui.text import markup_safe

ALL = "__all__"
STAFF = "staff"  # status filter: excluded by staff
WIDE = 150  # from this table width on, launch columns are shown too


def status_of(s: Shot) -> Text:
    return Text(s.status, style=STATUS_STYLE.get(s.status, ""))


def shot_values(s: Shot) -> dict:
    launch = s.launch or {}
    xz = impact_cm(s)
    return {"id": str(s.id), "player": s.player, "shot": f"{s.shot_type}/{s.target}", "type": s.shot_type,
            "target": s.target, "status": status_of(s),
            "speed": fmt(launch.get("speed_mps")), "spin": fmt(launch.get("spin_rps")),
            "aoa": fmt(launch.get("aoa_deg")), "x": fmt(xz[0] if xz else None), "z": fmt(xz[1] if xz else None),
            "r": fmt(radial_cm(s)), "file": s.original_name, "reason": "; ".join(s.reasons)}


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("inf")


SORT_KEYS = {
    "id": lambda s: s.id, "player": lambda s: name_sort_key(s.player), "type": lambda s: s.shot_type,
    "shot": lambda s: (s.shot_type, s.target.casefold()),
    "target": lambda s: s.target.casefold(), "status": lambda s: (s.excluded_by_staff, s.status),
    "speed": lambda s: _num((s.launch or {}).get("speed_mps")), "spin": lambda s: _num((s.launch or {}).get("spin_rps")),
    "aoa": lambda s: _num((s.launch or {}).get("aoa_deg")), "x": lambda s: _num((impact_cm(s) or (None,))[0]),
    "z": lambda s: _num((impact_cm(s) or (None, None))[1]), "r": lambda s: _num(radial_cm(s)),
    "file": lambda s: s.original_name.casefold(), "reason": lambda s: "; ".join(s.reasons),
}
SORT_CYCLE = ("id", "player", "r", "status", "speed", "file")


class ShotsTable(FitTable):
    """The shots of a session. Narrow: shot type and target in one column, no launch columns; wide:
    everything, and the room left goes to the file name and the reason."""

    COLUMNS = (Col("id", "id", 4), Col("player", "player", 10, flex=1, want=24), Col("shot", "shot", 10),
               Col("type", "type", 5), Col("target", "target", 6, flex=2, want=10),
               Col("status", "status", 8, cut="none"),
               Col("speed", "m/s", 4), Col("spin", "rev/s", 5), Col("aoa", "AoA°", 4),
               Col("x", "x cm", 6), Col("z", "z cm", 5), Col("r", "r cm", 5),
               Col("file", "file", 12, flex=3, cut="middle", want=48), Col("reason", "reason", 8, flex=4))
    sort_key = "id"
    sort_reverse = False
    BINDINGS = [Binding("home", "first_row", "First shot", show=False),
                Binding("end", "last_row", "Newest shot", show=False)]

    def action_first_row(self) -> None:
        if self.row_count:
            self.move_cursor(row=0)

    def action_last_row(self) -> None:
        if self.row_count:
            self.move_cursor(row=self.row_count - 1)

    def columns_for(self, width: int) -> tuple[Col, ...]:
        if width >= WIDE:
            drop = {"shot"}
        elif width >= 100:
            drop = {"shot", "speed", "spin", "aoa"}
        else:  # 80 columns: x, z and radial, readable names; file and reason are in the line below
            drop = {"type", "target", "speed", "spin", "aoa", "file", "reason"}
        return tuple(c for c in self.cols if c.key not in drop)

    def label_for(self, col: Col) -> str:
        if col.key == self.sort_key:
            return col.label + (" ▼" if self.sort_reverse else " ▲")
        return col.label


class ShotsScreen(MainScreen):
    MODE = "shots"
    AUTO_FOCUS = "#shots"
    BINDINGS = [Binding("enter", "open", "Open", show=True, priority=False),
                Binding("space", "mark", "Mark", show=False), Binding("a", "mark_all", "Mark all shown / none", show=False),
                Binding("s", "sort", "Sort"), Binding("m", "move", "Reassign"),
                Binding("x", "exclude", "Exclude"), Binding("i", "include", "Include"),
                Binding("d", "delete", "Delete"), Binding("ctrl+z", "undo", "Undo last import", show=False),
                Binding("r", "reload", "Reload", show=False), Binding("home", "first", "First shot", show=False),
                Binding("end", "last", "Newest shot", show=False)]

    def __init__(self) -> None:
        super().__init__()
        self.all_shots: list[Shot] = []
        self.shots: list[Shot] = []
        self.session_id: int | None = None
        self._want_session: int | None = None
        self._followed: int | None = None  # the watched session last followed (then staff may pick another)
        self._newest_on_load = True  # the cursor goes to the newest shot when a session is (re)loaded
        self.marked: set[int] = set()  # shot ids the actions apply to (else the highlighted shot)

    def compose(self) -> ComposeResult:
        yield NavBar(self.MODE)
        with Horizontal(classes="toolbar"):
            yield Label("Session", classes="toolbar-label")
            yield Select([], prompt="choose a session", id="shots-session", compact=True)
        with Horizontal(classes="toolbar", id="shots-filters"):
            yield Select([("all players", ALL)], value=ALL, allow_blank=False, id="f-player", compact=True)
            yield Select([("all types", ALL), ("wrist", "wrist"), ("slap", "slap")], value=ALL, allow_blank=False,
                         id="f-type", compact=True)
            yield Select([("all targets", ALL)], value=ALL, allow_blank=False, id="f-target", compact=True)
            yield Select([("any status", ALL), ("ok", "ok"), ("excluded", "excluded"),
                          ("excluded by staff", STAFF), ("error", "error")], value=ALL, allow_blank=False,
                         id="f-status", compact=True)
        yield ShotsTable(id="shots")
        yield Static("", id="shots-summary", classes="hint")
        yield Static("r x z: cm from target centre (x right+, z up+) · s sorts · space marks · a all",
                     classes="hint", id="shots-legend")
        yield Footer()

    # ------------------------------------------------------------------ loading
    def reload(self) -> None:
        self.papp.background(lambda: self.papp.core.run(list_sessions), self._sessions, what="shots")

    def action_reload(self) -> None:
        self.reload()

    def on_mount(self) -> None:
        self.watch(self.app, "watch_session", self._watched_changed, init=False)

    def on_screen_resume(self) -> None:
        self._newest_on_load = True  # coming back to the screen: the newest shot (Home goes to the top)
        self.reload()

    def _watched_changed(self, session_id: int | None) -> None:
        if session_id is not None and self.is_current:
            self.reload()

    def watched_session(self) -> int | None:
        """The session watch mode files into (while it is on or paused), which this screen follows."""
        if getattr(self.papp, "watch_state", "off") in ("off", "stopped"):
            return None
        return getattr(self.papp, "watch_session", None)

    def _sessions(self, sessions: list[Session]) -> None:
        sel = self.query_one("#shots-session", Select)
        ids = [s.id for s in sessions]
        watched = self.watched_session()
        keep = (self._want_session if self._want_session is not None else
                watched if watched is not None and watched != self._followed else sel.value)
        self._followed = watched
        if keep not in ids:
            first = default_session(sessions, self.papp.settings.get("last_session"))
            keep = first.id if first is not None else None
        self._want_session = None
        with self.prevent(Select.Changed):
            sel.set_options([(markup_safe(f"{s.id}: {s.date} {s.facility} ({s.n_shots} shots)".strip()), s.id) for s in sessions])
            if keep is not None:
                sel.value = keep
        if not ids:
            self.query_one("#shots-summary", Static).update("No sessions yet: create one on Sessions (2).")
        self.load_shots()

    def show_session(self, session_id: int) -> None:
        """Show this session's shots (enter on the Sessions screen)."""
        self._want_session = session_id
        sel = self.query_one("#shots-session", Select)
        try:
            sel.value = session_id
        except Exception:  # noqa: BLE001 - options not loaded yet: _sessions picks it up
            pass
        self.reload()

    def on_select_changed(self, event: Select.Changed) -> None:
        if event.select.id == "shots-session":
            if isinstance(event.value, int):
                self.papp.remember(last_session=event.value)
            self.load_shots()
        else:
            self._apply()

    def load_shots(self) -> None:
        sid = self.query_one("#shots-session", Select).value
        if not isinstance(sid, int):
            return
        if sid != self.session_id:
            self._newest_on_load = True
        self.session_id = sid
        self.papp.background(lambda: self.papp.core.run(list_shots, sid), self._loaded, what="shots",
                             group="shots-load", exclusive=True)

    def _loaded(self, shots: list[Shot]) -> None:
        if shots and self.all_shots and shots[0].session_id != self.all_shots[0].session_id:
            self.marked.clear()  # marks belong to the session they were made in
        self.all_shots = shots
        self.marked &= {s.id for s in shots}
        players = sorted({s.player for s in shots}, key=name_sort_key)
        targets = sorted({s.target for s in shots}, key=str.casefold)
        for sel_id, label, names in (("#f-player", "all players", players), ("#f-target", "all targets", targets)):
            sel = self.query_one(sel_id, Select)
            keep = sel.value
            with self.prevent(Select.Changed):
                sel.set_options([(label, ALL)] + [(markup_safe(n), n) for n in names])
                sel.value = keep if keep in names else ALL
        self._apply()
        if self._newest_on_load and self.shots:
            self._newest_on_load = False
            newest = max(range(len(self.shots)), key=lambda i: self.shots[i].id)
            self.query_one("#shots", ShotsTable).move_cursor(row=newest)

    # ------------------------------------------------------------------ filter and sort
    def _filters(self) -> dict[str, str]:
        return {k: self.query_one(f"#f-{k}", Select).value for k in ("player", "type", "target", "status")}

    def _apply(self) -> None:
        f = self._filters()

        def keep(s: Shot) -> bool:
            if f["player"] != ALL and s.player != f["player"]:
                return False
            if f["type"] != ALL and s.shot_type != f["type"]:
                return False
            if f["target"] != ALL and s.target != f["target"]:
                return False
            if f["status"] == STAFF:
                return s.excluded_by_staff
            return f["status"] == ALL or s.status == f["status"]
        table = self.query_one("#shots", ShotsTable)
        shown = [s for s in self.all_shots if keep(s)]
        shown.sort(key=SORT_KEYS[table.sort_key], reverse=table.sort_reverse)
        self.shots = shown
        table.set_rows([(str(s.id), self._values(s)) for s in shown])
        self._summary()

    def _values(self, s: Shot) -> dict:
        values = shot_values(s)
        if s.id in self.marked:
            values["id"] = Text("✓" + values["id"], style="bold")
        return values

    def _summary(self, current: Shot | None = None) -> None:
        n_ok = sum(s.status == "ok" for s in self.shots)
        total = len(self.all_shots)
        if not total:
            text = "No shots in this session yet: import captures (3) or watch a folder (4)."
        else:
            text = (f"{len(self.shots)} of {total} shot(s), {n_ok} ok"
                    + (f" · [b]{len(self.marked)} marked[/] (m x i d act on them)" if self.marked else "")
                    + (f" · shot {current.id}: {markup_safe(current.original_name)}"
                       + (f" — {markup_safe('; '.join(current.reasons))}" if current.reasons else " — ok")
                       if current is not None else "")
                    )
        self.query_one("#shots-summary", Static).update(text)

    def sort_by(self, key: str) -> None:
        table = self.query_one("#shots", ShotsTable)
        if table.sort_key == key:
            table.sort_reverse = not table.sort_reverse
        else:
            table.sort_key, table.sort_reverse = key, False
        self._apply()

    def action_sort(self) -> None:
        table = self.query_one("#shots", ShotsTable)
        i = SORT_CYCLE.index(table.sort_key) if table.sort_key in SORT_CYCLE else -1
        table.sort_key, table.sort_reverse = SORT_CYCLE[(i + 1) % len(SORT_CYCLE)], False
        self._apply()

    def on_data_table_header_selected(self, event: DataTable.HeaderSelected) -> None:
        key = event.column_key.value
        if key in SORT_KEYS:
            self.sort_by(key)

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        if 0 <= event.cursor_row < len(self.shots):
            self._summary(self.shots[event.cursor_row])

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        self.action_open()

    # ------------------------------------------------------------------ actions on the highlighted shot
    def current(self) -> Shot | None:
        table = self.query_one("#shots", ShotsTable)
        if not self.shots or table.row_count == 0:
            return None
        return self.shots[min(table.cursor_row, len(self.shots) - 1)]

    def action_open(self) -> None:
        shot = self.current()
        if shot is not None:
            self.app.push_screen(ShotScreen(shot.id))

    def action_mark(self) -> None:
        """Mark or unmark the highlighted shot, and move down (so space, space, space marks a run)."""
        shot = self.current()
        if shot is None:
            return
        self.marked ^= {shot.id}
        table = self.query_one("#shots", ShotsTable)
        row = table.cursor_row
        self._apply()
        table.move_cursor(row=min(row + 1, len(self.shots) - 1))

    def action_mark_all(self) -> None:
        """Mark every shot shown (the filters choose which), or clear the marks if they all are."""
        shown = {s.id for s in self.shots}
        self.marked = set() if shown and shown <= self.marked else self.marked | shown
        table = self.query_one("#shots", ShotsTable)
        row = table.cursor_row
        self._apply()
        table.move_cursor(row=row)

    def chosen(self) -> list[Shot]:
        """The marked shots (in the table's order, hidden ones too), else the highlighted one."""
        if self.marked:
            order = {s.id: i for i, s in enumerate(self.shots)}
            return sorted((s for s in self.all_shots if s.id in self.marked),
                          key=lambda s: (order.get(s.id, len(order)), s.id))
        shot = self.current()
        return [shot] if shot is not None else []

    def _after_change(self) -> None:
        self.marked.clear()
        self.reload()

    def _with_current(self, fn) -> None:
        shots = self.chosen()
        if not shots:
            self.app.notify("No shot selected", severity="warning")
            return
        fn(self, shots, self._after_change)

    def action_move(self) -> None:
        self._with_current(ask_move)

    def action_exclude(self) -> None:
        self._with_current(ask_exclude)

    def action_include(self) -> None:
        self._with_current(include)

    def action_delete(self) -> None:
        self._with_current(ask_delete)

    def action_undo(self) -> None:
        ask_undo(self, self.reload)

    def action_first(self) -> None:
        self.query_one("#shots", ShotsTable).action_first_row()

    def action_last(self) -> None:
        self.query_one("#shots", ShotsTable).action_last_row()


def shot_sigma(shot: Shot) -> Sigma | None:
    """The 1 sigma ellipse of a shot's predicted impact (cm), if it has one."""
    p = shot.prediction or {}
    xz = impact_cm(shot)
    sx, sz, corr = p.get("sigma_x_cm"), p.get("sigma_z_cm"), p.get("corr")
    if xz is None or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (sx, sz)):
        return None
    if not (sx > 0 and sz > 0):
        return None
    return Sigma(xz[0], xz[1], float(sx), float(sz), float(corr) if isinstance(corr, (int, float)) else 0.0)


def model_label(options: dict | None) -> str:
    """The model a shot was computed with, for the shot view."""
    o = options or {}
    if o.get("profile"):
        from puckapp.store.profiles import profile_summary

        return "profile " + profile_summary(str(o["profile"]), o, None, None)
    if not o:
        return "–"
    from puckapp.store.importer import ModelOptions

    return ModelOptions.from_json(o).label()


def load_shot_view(core, shot_id: int):
    """The shot, its session, the other ok shots at its target, and its flown trajectory."""
    shot = core.run(get_shot, shot_id)
    session = core.run(get_session, shot.session_id)
    others = [s for s in core.run(list_shots, shot.session_id)
              if s.target == shot.target and s.player == shot.player and s.status == "ok"]
    flight = shot_flight(shot, session.air_density) if shot.prediction else None
    return shot, session, others, flight


class ShotScreen(MainScreen):
    """One shot: numbers, trajectory (side and top), and the target face with the player's other
    shots; m reassigns, x excludes, i includes, d deletes."""

    BINDINGS = [Binding("escape,backspace", "back", "Back"), Binding("m", "move", "Reassign"),
                Binding("x", "exclude", "Exclude"), Binding("i", "include", "Include"),
                Binding("d", "delete", "Delete"), Binding("z", "zoom", "Zoom on 1σ")]

    def __init__(self, shot_id: int) -> None:
        super().__init__()
        self.shot_id = shot_id
        self.shot: Shot | None = None

    def compose(self) -> ComposeResult:
        yield TitleBar(f"Shot {self.shot_id}   [dim]esc back · m reassign · x exclude · i include · d delete · "
                       "z 1σ zoom[/]", id="shot-title")
        yield Static("loading…", id="shot-info")
        with Horizontal(id="shot-body"):
            yield TrajectoryView(id="shot-trajectory")
            yield TargetFace(id="shot-face")
        yield Footer()

    def on_mount(self) -> None:
        self.reload()

    def reload(self) -> None:
        self.papp.background(lambda: load_shot_view(self.papp.core, self.shot_id), self._show, what="shot")

    def action_back(self) -> None:
        self.dismiss(None)

    def _act(self, fn) -> None:
        if self.shot is not None:
            fn(self, self.shot, self.reload)

    def action_move(self) -> None:
        self._act(ask_move)

    def action_exclude(self) -> None:
        self._act(ask_exclude)

    def action_include(self) -> None:
        self._act(include)

    def action_delete(self) -> None:
        if self.shot is not None:
            ask_delete(self, self.shot, lambda: self.dismiss(None))

    def action_zoom(self) -> None:
        if not self.query_one(TargetFace).toggle_zoom():
            self.app.notify("This shot has no 1σ ellipse to zoom on (no per-shot uncertainty stored)",
                            severity="warning")

    def _show(self, result) -> None:
        shot, session, others, flight = result
        self.shot = shot
        launch = shot.launch or {}
        target = next((t for t in session.targets if t.name == shot.target), None)
        xz = impact_cm(shot)
        pred = shot.prediction or {}
        lines = [f"[b]{markup_safe(shot.player)}[/] · {shot.shot_type} · target {markup_safe(shot.target)} · session "
                 f"{session.id} ({session.date}) · {markup_safe(shot.original_name)}",
                 f"launch {fmt(launch.get('speed_mps'))} m/s, spin {fmt(launch.get('spin_rps'))} rev/s, "
                 f"AoA {fmt(launch.get('aoa_deg'))}°, elevation {fmt(launch.get('elevation_deg'))}°, "
                 f"azimuth {fmt(launch.get('azimuth_deg'))}°"]
        sigma = shot_sigma(shot)
        if xz is not None:
            lines.append(f"impact x {xz[0]:+.1f} cm, z {xz[1]:+.1f} cm, radial {fmt(radial_cm(shot))} cm, "
                         f"flight {fmt(pred.get('time_s'), '.3f')} s"
                         + (f", [magenta]1σ ±{sigma.sx_cm:.2f} × {sigma.sz_cm:.2f} cm[/]" if sigma else "")
                         + (" [red](hit the ice first)[/]" if pred.get("hit_ice") else ""))
        style = STATUS_STYLE.get(shot.status, "")
        status = f"[{style}]{shot.status}[/]" if style else shot.status
        model = f" · model: {markup_safe(model_label(shot.model_options))}"
        if shot.excluded_by_staff:
            lines.append(f"status {status}: [b]excluded by staff[/]: {markup_safe(shot.manual_exclusion or '')}"
                         " (i includes it again)")
        if shot.exclusions:
            lines.append(f"status {status}: " + markup_safe("; ".join(shot.exclusions)))
        elif not shot.excluded_by_staff:
            lines.append(f"status {status}{model}")
        if shot.exclusions or shot.excluded_by_staff:
            lines.append(model[3:])
        measured = None
        if shot.measured and shot.measured.get("x_cm") is not None:
            m = shot.measured
            err = (f" (model error {m['error_x_cm']:+.2f}, {m['error_z_cm']:+.2f} cm)"
                   if m.get("error_x_cm") is not None and m.get("error_z_cm") is not None else "")
            lines.append(f"measured x {m['x_cm']:+.1f} cm, z {m['z_cm']:+.1f} cm{err}")
            measured = (float(m["x_cm"]), float(m["z_cm"]))  # from the target centre, as the impact
        self.query_one("#shot-info", Static).update("\n".join(lines))
        traj = self.query_one(TrajectoryView)
        centre = pred.get("target_centre_m")
        if flight is not None and flight.trajectory is not None:
            traj.show(flight.trajectory.obs.position, centre, target.diameter_m / 2 if target else None)
        else:
            traj.show(None, message="no trajectory: " + ("the shot was not analysed" if not shot.prediction
                                                         else "no launch state stored"))
        marks = [Mark(*impact_cm(s), s.id, s.shot_type) for s in others if impact_cm(s) is not None]
        if xz is not None and all(m.shot_id != shot.id for m in marks):
            marks.append(Mark(xz[0], xz[1], shot.id, shot.shot_type))
        face = self.query_one(TargetFace)
        face.show(marks, diameter_m=target.diameter_m if target else None, height_m=target.height_m if target else None,
                  highlight=shot.id, caption=f"shot {shot.id} highlighted, {shot.player}'s others at {shot.target}",
                  sigma=sigma, measured=measured)
