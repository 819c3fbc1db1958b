"""Model profiles in the TUI: picking one on the session (its shots re-analysed, the session's model
shown on Import), and calibrating from the Sessions screen with progress, the result table, and a
refusal said in full with nothing stored."""

from __future__ import annotations

import shutil

import pytest
from textual.widgets import Input, ProgressBar, Select, SelectionList, Static

from puckapp.store import get_session, list_shots
from puckapp.store.profiles import add_profile, list_profiles
from tests.conftest import PROFILE
from tests.tui.conftest import idle, make_app, needs_import, until


def _text(widget) -> str:
    """What a widget shows, as plain text (a Rich table rendered the way the screen draws it)."""
    from rich.console import Console, ConsoleRenderable

    content = getattr(widget, "content", None)
    if isinstance(content, ConsoleRenderable) and not hasattr(content, "plain"):
        console = Console(width=max(widget.size.width, 40), record=True, file=open("/dev/null", "w"))
        console.print(content)
        return console.export_text()
    r = widget.render()
    return getattr(r, "plain", str(r))


def screen_name(app) -> str:
    return app.screen.__class__.__name__


@pytest.fixture
def study_core(small_study_template, tmp_path):
    """A Core on a copy of the small validation study (sessions A and B, 12 measured shots each)."""
    from puckapp.tui.core import Core

    template, ids, _ = small_study_template
    shutil.copytree(template, tmp_path / "data")
    c = Core.open(tmp_path / "data")
    yield c, ids
    c.close()


@needs_import
async def test_picking_a_profile_on_the_session_reanalyses_its_shots(imported, tmp_path):
    add_profile(imported.store, "rink", PROFILE, session_ids=[1], n_shots=12)
    before = {s.id: s.prediction["x_cm"] for s in list_shots(imported.store, 1) if s.status == "ok"}
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(200, 50)) as pilot:
        await pilot.press("2")
        await idle(app, pilot)
        assert "model: default" in _text(app.screen.query_one("#session-info"))
        await pilot.press("e")
        await until(pilot, lambda: screen_name(app) == "SessionForm")
        form = app.screen
        model = form.query_one("#s-profile", Select)
        model.focus()
        await pilot.press("enter", "down", "enter")  # open the list, the profile below "default model"
        await pilot.pause()
        assert model.value == form.chosen_profile().id
        assert "Magnus k 0.200" in _text(form.query_one("#s-profile-hint"))
        await pilot.press("ctrl+s")
        await until(pilot, lambda: screen_name(app) == "SessionsScreen", timeout=60)
        await idle(app, pilot)
        assert "model: profile 'rink'" in _text(app.screen.query_one("#session-info"))
        # the Import screen says which model the chosen session's shots get
        await pilot.press("3")
        await idle(app, pilot)
        app.screen.query_one("ShotAssignment").select(session_id=1)
        await pilot.pause()
        assert "profile rink" in _text(app.screen.query_one("#import-model"))
    assert get_session(imported.store, 1).profile == "rink"
    shots = [s for s in list_shots(imported.store, 1) if s.status == "ok"]
    assert len(shots) == len(before) and all(s.model_options["profile"] == "rink" for s in shots)
    assert all(s.prediction["x_cm"] != before[s.id] for s in shots)


@needs_import
async def test_a_refused_calibration_says_why_and_stores_nothing(imported, tmp_path):
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("2", "k")
        await until(pilot, lambda: screen_name(app) == "CalibrateScreen")
        await idle(app, pilot)
        screen = app.screen
        await pilot.press("ctrl+r")  # no name yet: said, nothing run
        await pilot.pause()
        assert "Type a name" in _text(screen.query_one("#cal-status"))
        screen.query_one("#cal-name", Input).value = "demo"
        await pilot.press("ctrl+r")
        await until(pilot, lambda: "Refused" in _text(screen.query_one("#cal-status")), timeout=60)
        status = " ".join(_text(screen.query_one("#cal-status")).split())
        # the demo store holds one left-handed player: the Magnus k cannot be told from an offset
        assert "cannot identify the Magnus k: it needs left- and right-handed shots" in status
        assert "found 10 left and 0 right" in status and "Nothing was stored." in status
        assert not screen.running and screen.query_one("#cal-name", Input).disabled is False
    assert list_profiles(imported.store) == []


SIZES = [pytest.param((80, 24), id="80x24"), pytest.param((200, 50), id="200x50")]


@pytest.mark.parametrize("size", SIZES)
def test_calibrating_from_the_sessions_screen_shows_progress_and_the_result(snap_compare, study_core, tmp_path,
                                                                            monkeypatch, size):
    """k on Sessions, the name typed ("2" and "k" stay text on a form), ctrl+r: the fit runs in a
    worker with a moving progress bar, the result table and the stored profile appear (snapshot)."""
    core, ids = study_core
    monkeypatch.setattr("puckapp.store.profiles.utc_now", lambda: "2026-12-20T10:00:00+00:00")
    seen: list[float] = []
    shown: dict[str, str] = {}
    from puckapp.tui.screens.calibrate import CalibrateScreen

    report = CalibrateScreen._progress

    def spy(self, fraction, what):  # every update the worker sends (the fit can outrun a poll)
        seen.append(round(100 * fraction))
        report(self, fraction, what)
    monkeypatch.setattr(CalibrateScreen, "_progress", spy)

    async def run_before(pilot):
        app = pilot.app
        await pilot.press("2")
        await idle(app, pilot)
        app.screen.query_one("#sessions").move_cursor(row=[s.id for s in app.screen.sessions].index(ids["A"]))
        await pilot.press("k")
        await until(pilot, lambda: screen_name(app) == "CalibrateScreen")
        await idle(app, pilot)
        screen = app.screen
        assert screen.query_one("#cal-sessions", SelectionList).selected == [ids["A"]]
        await pilot.press("tab", *"Rink 2k")
        await pilot.press("backspace")
        await pilot.pause()
        assert screen.query_one("#cal-name", Input).value == "Rink 2" and screen_name(app) == "CalibrateScreen"
        bar = screen.query_one("#cal-progress", ProgressBar)
        await pilot.press("ctrl+r")

        def finished() -> bool:
            seen.append(bar.progress)
            return not screen.running and "Stored" in _text(screen.query_one("#cal-status"))
        await until(pilot, finished, timeout=120, step=0.05)
        await idle(app, pilot)
        shown["status"] = _text(screen.query_one("#cal-status"))
        shown["result"] = _text(screen.query_one("#cal-result", Static))
        shown["profiles"] = str(screen.query_one("#cal-profiles").row_count)
        app.clear_notifications()
        await pilot.pause()
    assert snap_compare(make_app(core, tmp_path), terminal_size=size, run_before=run_before)
    assert "Stored model profile 'Rink 2'" in shown["status"] and "MAE" in shown["status"]
    for label in ("C_L scale", "Magnus k", "MAE before", "MAE after", "CV MAE", "x bias L", "95 % interval"):
        assert label in shown["result"], label
    assert seen[-1] == 100 and any(0 < p < 100 for p in seen)  # it moved while the fit ran
    assert shown["profiles"] == "1"
    (p,) = list_profiles(core.store)
    assert p.name == "Rink 2" and p.session_ids == (ids["A"],) and p.parameters["magnus"] is True
    assert p.fit["mae_after_cm"] < p.fit["mae_before_cm"]
    assert f"{p.fit['cv_mae_cm']:.2f} cm" in shown["result"]


@needs_import
async def test_the_shot_view_draws_the_1_sigma_ellipse_and_zooms_on_it(imported, tmp_path):
    from puckapp.tui.components.target_face import TargetFace

    app = make_app(imported, tmp_path)
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.press("5")
        await idle(app, pilot)
        await pilot.press("home", "enter")  # the first shot (the screen opens on the newest)
        await until(pilot, lambda: screen_name(app) == "ShotScreen")
        await idle(app, pilot)
        face = app.screen.query_one(TargetFace)
        shot = app.screen.shot
        sx, sz = shot.prediction["sigma_x_cm"], shot.prediction["sigma_z_cm"]
        assert face.sigma is not None and (face.sigma.sx_cm, face.sigma.sz_cm) == (sx, sz)
        assert f"1σ ±{sx:.2f}×{sz:.2f} cm" in face.render().plain
        assert f"1σ ±{sx:.2f} × {sz:.2f} cm" in _text(app.screen.query_one("#shot-info"))
        await pilot.press("z")
        await pilot.pause()
        zoomed = face.render().plain
        assert face.zoom and "zoom" in zoomed and "o measured" in zoomed
        picture = zoomed.rsplit("\n", 1)[0]
        assert "X" in picture and "o" in picture  # the shot and its measured position, ellipse around
        # 2 sigma and M fit the window, which is a few cm wide: the ellipse spans several dots
        width = float(zoomed.split("zoom ")[1].split(" cm")[0])
        assert 2.0 <= width <= 10 * max(sx, sz) + 2 * abs(shot.measured["error_x_cm"]) + 3
        await pilot.press("z")
        await pilot.pause()
        assert not face.zoom and "net 183×122 cm" in face.render().plain
