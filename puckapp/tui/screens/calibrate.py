"""Calibrate the model to validation shots: pick sessions, name the profile and the parameters to
fit, run the fit in a worker with a progress bar, and see the result (MAE before / after, the
cross-validated MAE, the 95 % intervals). A refusal is said in full and stores nothing. The stored
profiles are listed below; a session uses one once it is set on the session (Sessions, e)."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.widgets import Footer, ProgressBar, Static

from puckapp.errors import PuckappError
from puckapp.tui.components.calibration import (
    CalibrationForm, CalibrationRequest, ProfilesTable, SessionChoice, fit_table, profile_rows,
    refusal_text,
)
from puckapp.tui.components.nav import TitleBar
from puckapp.tui.screens.base import MainScreen
from puckapp.tui.text import markup_safe


def load_calibration_choices(core) -> tuple[list[SessionChoice], list, dict[int, list[int]]]:
    """Sessions with their usable shot counts, the stored profiles and the sessions using each."""
    from puckapp.store import list_sessions
    from puckapp.store.profiles import calibration_shots, list_profiles, sessions_using

    def read(store):
        choices = []
        for s in list_sessions(store):
            usable = len(calibration_shots(store, [s.id])[0]) if s.n_shots else 0
            choices.append(SessionChoice(s.id, s.date, s.facility, usable, s.n_shots))
        profiles = list_profiles(store)
        return choices, profiles, {p.id: sessions_using(store, p.id) for p in profiles}
    return core.run(read)


class CalibrateScreen(MainScreen):
    """A form screen (FORM: the app's one-key shortcuts are off here)."""

    FORM = True
    AUTO_FOCUS = "#cal-sessions"
    BINDINGS = [Binding("ctrl+r", "calibrate", "Calibrate"), Binding("escape", "back", "Back")]

    def __init__(self, chosen: set[int] | None = None) -> None:
        super().__init__()
        self.chosen = set(chosen or ())
        self.running = False
        self._filled = False

    def compose(self) -> ComposeResult:
        yield TitleBar("Calibrate the model   "
                       "[dim]ctrl+r calibrate · space picks · esc back[/]", id="cal-title")
        with Horizontal(id="cal-body"):
            with VerticalScroll(id="cal-form-box"):
                yield CalibrationForm(id="cal-form")
                with Horizontal(classes="buttons"):
                    yield ProgressBar(total=100, show_eta=False, id="cal-progress")
                yield Static("Pick sessions whose shots have a measured position, name the profile, "
                             "ctrl+r.", id="cal-status")
            with Vertical(id="cal-side"):
                yield Static("No calibration run yet.", id="cal-result")
                yield Static("[b]Stored profiles[/]", classes="form-heading")
                yield ProfilesTable(id="cal-profiles")
        yield Footer()

    def on_mount(self) -> None:
        self.reload()

    def on_screen_resume(self) -> None:  # nothing to refresh behind a dialog
        pass

    def reload(self) -> None:
        self.papp.background(lambda: load_calibration_choices(self.papp.core), self._fill, what="calibrate")

    def _fill(self, result) -> None:
        choices, profiles, used = result
        form = self.query_one(CalibrationForm)
        if not self._filled:
            form.set_sessions(choices, self.chosen)
            self._filled = True
            if not choices:
                self._status("[yellow]No sessions yet: create one and import validation shots first.[/]")
        self.query_one(ProfilesTable).set_rows(profile_rows(profiles, used))

    def _status(self, text: str) -> None:
        self.query_one("#cal-status", Static).update(text)

    # ------------------------------------------------------------------ run
    def action_calibrate(self) -> None:
        self.query_one(CalibrationForm).submit()

    def on_calibration_form_invalid(self, event: CalibrationForm.Invalid) -> None:
        self.app.notify(event.problem, severity="warning", markup=False)
        self._status(f"[yellow]{markup_safe(event.problem)}[/]")

    def on_calibration_form_submitted(self, event: CalibrationForm.Submitted) -> None:
        if self.running:
            self.app.notify("A calibration is already running", severity="warning")
            return
        self.run(event.request)

    def run(self, req: CalibrationRequest) -> None:
        from puckapp.store.profiles import calibrate_profile

        self.running = True
        self.query_one(CalibrationForm).set_running(True)
        bar = self.query_one("#cal-progress", ProgressBar)
        bar.update(total=100, progress=0)
        self._status(f"[yellow]Calibrating on session(s) {', '.join(map(str, req.session_ids))}…[/]")
        app = self.papp

        def progress(fraction: float, what: str) -> None:
            app.call_from_thread(self._progress, fraction, what)

        def job():
            with app.core.fresh() as store:
                try:
                    return calibrate_profile(store, req.session_ids, req.name, fit=req.fit, notes=req.notes,
                                             replace=req.replace, progress=progress)
                except PuckappError as exc:  # a refusal (too few shots, ...) or a bad name: said in full
                    return exc
        app.background(job, self._done, what="calibrate", group="calibrate", on_error=self._failed)

    def _progress(self, fraction: float, what: str) -> None:
        self.query_one("#cal-progress", ProgressBar).update(progress=round(100 * fraction))
        self._status(f"[yellow]Calibrating: {markup_safe(what)}…[/]")

    def _finish(self) -> None:
        self.running = False
        self.query_one(CalibrationForm).set_running(False)

    def _failed(self) -> None:
        self._finish()
        self._status("[red]The calibration stopped (see the notification). Nothing was stored.[/]")

    def _done(self, outcome) -> None:
        self._finish()
        if isinstance(outcome, PuckappError):
            self.query_one("#cal-progress", ProgressBar).update(progress=0)
            self._status(refusal_text(str(outcome)))
            self.app.notify(f"Calibration refused: {outcome}. Nothing was stored.", severity="error",
                            markup=False, timeout=10)
            return
        p = outcome.profile
        self.query_one("#cal-progress", ProgressBar).update(progress=100)
        self.query_one("#cal-result", Static).update(fit_table(p.name, outcome.fit, p.session_ids,
                                                               outcome.reanalysed, narrow=self.size.width < 110))
        fit = outcome.fit
        what = "Replaced" if outcome.replaced else "Stored"
        self._status(f"[green]{what} model profile '{markup_safe(p.name)}'[/]: MAE {fit['mae_before_cm']:.2f} → "
                     f"{fit['mae_after_cm']:.2f} cm (cross-validated {fit['cv_mae_cm']:.2f} cm). "
                     "Set it on a session: Sessions, e.")
        self.app.notify(f"{what} model profile '{p.name}'", markup=False)
        self.reload()

    def action_back(self) -> None:
        if self.running:
            self.app.notify("A calibration is running: it takes a few seconds", severity="warning")
            return
        self.dismiss(None)
