"""The session form: a new session (empty, or copying another's setup) or an edit of a stored one.

Date, facility, air conditions (density live), reference marker (picked from a sample capture's
markers), targets, notes, and the live target sketch (side by side when wide; pinned at the bottom
when narrow, ctrl+k hides it). Escape asks before it throws away a changed form; an error on save
leaves the form open with everything typed.
"""

from __future__ import annotations

from pathlib import Path

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.widgets import Button, Footer, Input, Label, OptionList, Select, Static
from textual.widgets.option_list import Option

from puckapp.store import Session, SessionEdit, TargetChange, create_session, edit_session
from puckapp.tui.components.conditions import AirConditions
from puckapp.tui.components.fields import TextField
from puckapp.tui.components.modals import GuardedForm
from puckapp.tui.components.nav import TitleBar
from puckapp.tui.components.target_editor import TargetEditor, TargetEntry
from puckapp.tui.components.target_sketch import SketchTarget, TargetSketch
from puckapp.tui.core import fmt
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.text import markup_safe, plain

DEFAULT_MODEL = "default"  # the model select's value for "no profile"


def sketch_targets(targets) -> list[SketchTarget]:
    return [SketchTarget(t.name, tuple(t.offset), t.diameter_m) for t in targets]


class SessionForm(GuardedForm, MainScreen):
    """mode "new" (optionally `like` a session: its setup, today's date) or "edit" (`session`)."""

    FORM = True
    BINDINGS = [Binding("ctrl+s", "save", "Save"), Binding("escape", "cancel", "Cancel"),
                Binding("ctrl+l", "load_markers", "Load sample markers"),
                Binding("ctrl+k", "toggle_sketch", "Show/hide sketch")]

    def __init__(self, today: str, *, session: Session | None = None, like: Session | None = None,
                 shots_at: dict[int, int] | None = None, reference_m=None, profiles=()) -> None:
        super().__init__()
        self.today = today
        self.session = session  # editing this one
        self.like = like
        self.profiles = {p.id: p for p in profiles}  # the model profiles to choose from
        self.shots_at = shots_at or {}
        self.reference_m: tuple[float, float, float] | None = reference_m
        self._marker_info: dict = {}

    @property
    def editing(self) -> bool:
        return self.session is not None

    def _title(self) -> str:
        keys = "[dim]ctrl+s save · esc cancel · tab next field · ctrl+k sketch[/]"
        if self.session is not None:
            return f"Edit session {self.session.id} ({self.session.date})   {keys}"
        if self.like is not None:
            return f"New session like session {self.like.id} ({self.like.date})   {keys}"
        return f"New session   {keys}"

    def compose(self) -> ComposeResult:
        src = self.session or self.like
        yield TitleBar(self._title(), id="form-title")
        with Horizontal(id="form-body"):
            with VerticalScroll(id="session-form"):
                with Horizontal(classes="row"):
                    with Vertical(classes="field"):
                        yield Label("Date YYYY-MM-DD")
                        yield TextField(self.session.date if self.session else self.today, id="s-date",
                                        placeholder="e.g. 2026-11-14")
                    with Vertical(classes="field wide"):
                        yield Label("Facility")
                        yield TextField(src.facility if src else "", placeholder="e.g. off-ice lab",
                                        id="s-facility")
                with Horizontal(classes="row"):
                    with Vertical(classes="field"):
                        yield Label("Model profile")
                        yield Select(self._model_options(), value=self._initial_model(), allow_blank=False,
                                     id="s-profile", compact=True)
                    with Vertical(classes="field wide"):
                        yield Label("")
                        yield Static(self._model_hint(self._initial_model()), id="s-profile-hint",
                                     classes="hint")
                yield AirConditions(id="s-air")
                yield Static("[b]Reference marker[/] — the still marker the targets are measured from "
                             "(Appendix C)", classes="form-heading")
                with Horizontal(classes="row"):
                    with Vertical(classes="field wide"):
                        yield Label("Sample capture (lists markers, stillest first)")
                        yield TextField(placeholder="e.g. captures/trial01.c3d, then enter", id="s-sample")
                    with Vertical(classes="field"):
                        yield Label("Reference marker name")
                        yield TextField((src.reference_marker or "") if src else "", placeholder="e.g. REF",
                                        id="s-ref")
                yield OptionList(id="s-markers", classes="hidden")
                yield Static("[b]Targets[/] — offset c from the reference marker to each target centre, "
                             "metres (+x right, +y toward the target, +z up); ctrl+t adds the row, enter "
                             "on a target changes it", classes="form-heading")
                entries = []
                if src is not None:
                    for t in src.targets:
                        from puckapp.store import TargetSpec

                        spec = TargetSpec(t.name, tuple(t.offset), t.diameter_m, t.height_m)
                        entries.append(TargetEntry(spec, t.id, t.name, self.shots_at.get(t.id, 0))
                                       if self.session is not None else TargetEntry(spec))
                yield TargetEditor(id="s-targets", entries=entries)
                yield Label("Notes")
                yield TextField(self.session.notes if self.session else "", placeholder="optional, e.g. U18 camp",
                                id="s-notes")
                with Horizontal(classes="buttons"):
                    yield Button("Save session (ctrl+s)", variant="primary", id="s-save", compact=True)
                    yield Button("Cancel (esc)", id="s-cancel", compact=True)
            yield TargetSketch(id="s-sketch")
        yield Footer()

    # ------------------------------------------------------------------ model profile
    def _unreadable_profile(self) -> tuple[int, str] | None:
        """(id, name) of the session's profile when it is not among the readable ones (damaged)."""
        src = self.session or self.like
        pid = src.profile_id if src is not None else None
        if pid is None or pid in self.profiles:
            return None
        return pid, (getattr(src, "profile", None) or f"#{pid}")

    def _model_options(self) -> list:
        unreadable = self._unreadable_profile()
        extra = [(plain(f"profile {unreadable[1]} (unreadable)"), unreadable[0])] if unreadable else []
        return [("default model", DEFAULT_MODEL)] + [(plain(f"profile {p.name}"), p.id)
                                                     for p in self.profiles.values()] + extra

    def _initial_model(self):
        src = self.session or self.like
        pid = src.profile_id if src is not None else None
        return pid if pid in self.profiles or (pid is not None and self._unreadable_profile()) else DEFAULT_MODEL

    def _model_hint(self, value) -> str:
        unreadable = self._unreadable_profile()
        if unreadable and value == unreadable[0]:
            return "its stored data cannot be read: run `puckapp doctor`; saving keeps it as the model"
        p = self.profiles.get(value) if isinstance(value, int) else None
        if p is None:
            return ("the shipped model: no calibration" if self.profiles else
                    "no profiles yet: calibrate on validation shots (Sessions, k)")
        fit = p.fit or {}
        mae = (f" · MAE {fit['mae_after_cm']:.2f} cm, cross-validated {fit['cv_mae_cm']:.2f} cm"
               if isinstance(fit.get("mae_after_cm"), float) and isinstance(fit.get("cv_mae_cm"), float) else "")
        return markup_safe(p.summary() + mae)

    def chosen_profile(self):
        """The Profile chosen in the model select, or None for the default model (or an unreadable one)."""
        value = self.query_one("#s-profile", Select).value
        return self.profiles.get(value) if isinstance(value, int) else None

    def chosen_profile_id(self) -> int | None:
        """The id chosen in the model select (an unreadable profile's too), or None for the default model."""
        value = self.query_one("#s-profile", Select).value
        return value if isinstance(value, int) else None

    def on_select_changed(self, event: Select.Changed) -> None:
        if event.select.id == "s-profile":
            self.query_one("#s-profile-hint", Static).update(self._model_hint(event.value))

    def on_mount(self) -> None:
        src = self.session or self.like
        if src is not None:
            self.query_one(AirConditions).set_values(src.temperature_c, src.humidity_pct, src.pressure_pa,
                                                     src.air_density)
        self.query_one("#s-date", Input).focus()
        self._sketch()
        self.call_after_refresh(self.mark_clean)

    def extra_state(self) -> tuple:
        return tuple((e.target_id, e.spec) for e in self.query_one(TargetEditor).entries)

    def _sketch(self) -> None:
        editor = self.query_one(TargetEditor)
        targets = [e.spec for e in editor.all_targets()]
        self.query_one("#s-sketch", TargetSketch).show(sketch_targets(targets), self.reference_m)

    def on_target_editor_changed(self, event: TargetEditor.Changed) -> None:
        self._sketch()

    def action_toggle_sketch(self) -> None:
        self.query_one("#s-sketch").toggle_class("collapsed")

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
            ol.add_option(Option(f"{markup_safe(m.label):<16} moves {fmt(m.motion_mm, '8.1f')} mm   seen "
                                 f"{m.visible_pct:5.1f} %", id=m.label))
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

    def action_save(self) -> None:
        editor = self.query_one(TargetEditor)
        entries = editor.all_targets()  # a complete row not yet added counts too
        if not entries:
            self.app.notify("Add at least one target (name and offset c), then save", severity="error")
            self.query_one("#t-name", Input).focus()
            return
        cond = self.query_one(AirConditions).read()
        if cond.error:
            self.app.notify(f"Air conditions: {cond.error}", severity="error", markup=False)
            return
        value = {k: self.query_one(f"#{k}", Input).value.strip() for k in ("s-date", "s-facility", "s-ref", "s-notes")}
        app = self.papp
        profile_id = self.chosen_profile_id()
        if self.session is None:
            from puckapp.physics import air_density

            like = self.like.id if self.like is not None else None

            def job():
                return app.core.run(
                    create_session, date=value["s-date"], facility=value["s-facility"],
                    temperature_c=cond.temperature_c, humidity_pct=cond.humidity_pct, pressure_pa=cond.pressure_pa,
                    air_density=(self.like.air_density if self.like is not None and cond.temperature_c is None
                                 else None),
                    density_fn=air_density if cond.temperature_c is not None else None,
                    reference_marker=value["s-ref"] or None, notes=value["s-notes"],
                    targets=[e.spec for e in entries], like=like, profile=profile_id)
            app.background(job, self.dismiss, what="new session")
            return
        edit = self._edit(value, cond, entries)

        def edit_job():
            with app.core.fresh() as store:
                return edit_session(store, self.session.id, edit)
        self._show_saving(edit)
        app.background(edit_job, self._edited, what=f"edit session {self.session.id}", on_error=self._save_failed)

    def _show_saving(self, edit: SessionEdit) -> None:
        """While the edit re-analyses the session's shots: say so, with the seconds going by."""
        import time

        n = getattr(self.session, "n_shots", 0) or 0
        what = f"re-analysing up to {n} shot(s) from their captures" if n else "saving"
        start = time.monotonic()
        self.loading_note = self.app.notify(f"Session {self.session.id}: {what}…", markup=False, timeout=3)

        def tick() -> None:
            self.sub_title = f"{what}… {time.monotonic() - start:.0f} s"
            title = self.query("#form-title")
            if title:
                title.first().update(f"Edit session {self.session.id}   [b yellow]{what}… "
                                     f"{time.monotonic() - start:.0f} s[/]")
        self._saving_timer = self.set_interval(0.5, tick)
        tick()
        self.query_one("#form-body").loading = True

    def _stop_saving(self) -> None:
        timer = getattr(self, "_saving_timer", None)
        if timer is not None:
            timer.stop()
        self.query_one("#form-body").loading = False

    def _edited(self, result) -> None:
        self._stop_saving()
        self.dismiss(result)

    def _save_failed(self) -> None:
        self._stop_saving()

    def _edit(self, value: dict, cond, entries: list[TargetEntry]) -> SessionEdit:
        s = self.session
        assert s is not None
        air: dict = {}
        typed = (cond.temperature_c, cond.humidity_pct, cond.pressure_pa)
        if typed != (s.temperature_c, s.humidity_pct, s.pressure_pa):
            if all(v is None for v in typed):
                air = {"clear_air": True} if s.temperature_c is not None else {}
            else:
                air = {"temperature_c": typed[0], "humidity_pct": typed[1], "pressure_pa": typed[2]}
        kept = {e.target_id for e in entries if e.target_id is not None}
        changes, added = [], []
        by_id = {t.id: t for t in s.targets}
        for e in entries:
            if e.target_id is None:
                added.append(e.spec)
                continue
            t = by_id[e.target_id]
            if (e.spec.name, tuple(e.spec.offset), e.spec.diameter_m, e.spec.height_m) != (
                    t.name, tuple(t.offset), t.diameter_m, t.height_m):
                changes.append(TargetChange(t.name, new_name=e.spec.name, offset=tuple(e.spec.offset),
                                            diameter_m=e.spec.diameter_m, height_m=e.spec.height_m))
        removed = tuple(t.name for t in s.targets if t.id not in kept)
        profile, pid = self.chosen_profile(), self.chosen_profile_id()
        model = {}
        if pid != s.profile_id:
            model["profile"] = profile.name if profile else "default"
        return SessionEdit(date=value["s-date"] if value["s-date"] != s.date else None,
                           facility=value["s-facility"] if value["s-facility"] != s.facility else None,
                           reference_marker=(value["s-ref"] if value["s-ref"] != (s.reference_marker or "")
                                             else None),
                           notes=value["s-notes"] if value["s-notes"] != s.notes else None,
                           add_targets=tuple(added), edit_targets=tuple(changes), remove_targets=removed, **air,
                           **model)
