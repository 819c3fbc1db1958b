"""Pilot tests of the Reports screen: the staff PDF, regenerating a report, and Export."""

from __future__ import annotations

from textual.widgets import Select, Static

from puckapp.report.export import read_export
from puckapp.report.naming import report_identity
from puckapp.store import list_shots
from tests.tui.conftest import idle, make_app, needs_import


def _text(widget) -> str:
    r = widget.render()
    return getattr(r, "plain", str(r))


@needs_import
async def test_staff_pdf_then_player_pdf_twice_says_replaced(imported, tmp_path):
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("6")
        await idle(app, pilot)
        app.screen.select(player="Alex Tremblay", session_id=1)
        await idle(app, pilot)
        await pilot.press("s")
        await idle(app, pilot)
        staff = app.screen.last_report
        assert staff.name == "Alex_Tremblay_p1_s1_2026-11-14_staff.pdf" and staff.exists()
        assert report_identity(staff).endswith("kind=staff")
        await pilot.press("g")
        await idle(app, pilot)
        player = app.screen.last_report
        assert player.name == "Alex_Tremblay_p1_s1_2026-11-14.pdf"
        assert "written" in _text(app.screen.query_one("#r-status", Static))
        await pilot.press("g")
        await idle(app, pilot)
        assert "replaced" in _text(app.screen.query_one("#r-status", Static))
        assert sorted(p.name for p in (tmp_path / "reports").glob("*.pdf")) == [player.name, staff.name]


@needs_import
async def test_export_writes_the_chosen_shots_in_the_chosen_format(imported, tmp_path):
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("6")
        await idle(app, pilot)
        app.screen.select(player="Alex Tremblay", session_id=1)
        app.screen.query_one("#r-format", Select).value = "json"
        await idle(app, pilot)
        await pilot.press("e")
        await idle(app, pilot)
        path = app.screen.last_export
        assert path.name == "Alex_Tremblay_p1_s1_shots.json"
        df = read_export(path)
        assert sorted(df["shot_id"]) == sorted(s.id for s in list_shots(imported.store))
        assert f"Exported {len(df)} shot(s)" in _text(app.screen.query_one("#r-status", Static))


@needs_import
async def test_session_summary_needs_a_session_not_a_player(imported, tmp_path):
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("6")
        await idle(app, pilot)
        await pilot.press("u")  # all sessions chosen: refused with a notice, nothing written
        await idle(app, pilot)
        assert not (tmp_path / "reports").exists() or not list((tmp_path / "reports").glob("Session_*"))
        app.screen.select(session_id=1)
        await idle(app, pilot)
        await pilot.press("u")
        await idle(app, pilot)
        path = app.screen.last_report
        assert path.name == "Session_s1_2026-11-14_summary.pdf" and path.exists()
        assert report_identity(path) == "puckapp-report player=0 scope=s1_2026-11-14 kind=session"
        status = _text(app.screen.query_one("#r-status", Static))
        assert "Session summary written" in status and "1 player(s)" in status
