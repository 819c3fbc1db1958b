"""Pilot tests of each staff flow: players, sessions, import, shots, reports, watch, help, palette."""

from __future__ import annotations


import pytest
from textual.widgets import DataTable, Input, Static

from puckapp.physics import air_density
from puckapp.store import get_player, list_players, list_sessions, list_shots
from tests.tui.conftest import demo_files, idle, make_app, needs_import


def _text(widget) -> str:
    r = widget.render()
    return getattr(r, "plain", str(r))


async def test_add_player_with_left_hand(core, tmp_path):
    app = make_app(core, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await idle(app, pilot)
        await pilot.press("a")
        await pilot.pause()
        await pilot.press(*"Jo Lee")
        await pilot.press("tab", "enter")  # open the hand list (Left, Right), pick Left
        await pilot.pause()
        await pilot.press("up", "enter")
        await pilot.pause()
        await pilot.press("ctrl+s")
        await idle(app, pilot)
        players = list_players(core.store)
        assert [(p.name, p.hand) for p in players] == [("Jo Lee", "L")]
        table = app.screen.query_one("#players", DataTable)
        assert table.row_count == 1
        assert table.get_row_at(0)[1:3] == ["Jo Lee", "left"]


async def test_empty_player_name_is_refused_in_the_form(core, tmp_path):
    app = make_app(core, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("a", "ctrl+s")
        await pilot.pause()
        assert "must not be empty" in _text(app.screen.query_one("#player-error", Static))
        await pilot.press("escape")
        await idle(app, pilot)
        assert list_players(core.store) == []


async def test_edit_then_delete_player_with_confirmation(seeded, tmp_path):
    app = make_app(seeded, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await idle(app, pilot)
        await pilot.press("e")
        await pilot.pause()
        name = app.screen.query_one("#player-name", Input)
        name.value = "Alex T."
        await pilot.press("ctrl+s")
        await idle(app, pilot)
        assert get_player(seeded.store, 1).name == "Alex T."
        await pilot.press("d")
        await pilot.pause()
        await pilot.press("n")  # cancel first: nothing deleted
        await idle(app, pilot)
        assert len(list_players(seeded.store)) == 1
        await pilot.press("d")
        await pilot.pause()
        await pilot.press("y")
        await idle(app, pilot)
        assert list_players(seeded.store) == []
        assert app.screen.query_one("#players", DataTable).row_count == 0


async def test_create_session_with_target_and_live_air_density(core, tmp_path):
    app = make_app(core, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("2")
        await idle(app, pilot)
        await pilot.press("n")
        await pilot.pause()
        screen = app.screen
        assert screen.query_one("#s-date", Input).value == "2026-01-15"
        screen.query_one("#s-facility", Input).value = "Lab A"
        screen.query_one("#temperature", Input).focus()
        await pilot.press(*"15", "tab", *"40", "tab", *"1013")
        await pilot.pause()
        rho_text = _text(screen.query_one("#rho", Static))
        assert "between 50000 and 120000 Pa" in rho_text and "pascals" in rho_text
        await pilot.press(*"25")
        await pilot.pause()
        expected = air_density(15.0, 40.0, 101325.0)
        assert f"{expected:.4f}" in _text(screen.query_one("#rho", Static))
        screen.query_one("#s-ref", Input).value = "REF"
        screen.query_one("#t-name", Input).focus()
        await pilot.press(*"near", "tab", *"2", "tab", *"6", "tab", *"0.76")
        await pilot.pause()
        sketch = screen.query_one("#s-sketch")
        assert [t.name for t in sketch.targets] == ["near"]  # the row being typed is already sketched
        await pilot.press("ctrl+t")
        await pilot.pause()
        assert screen.query_one("#targets", DataTable).row_count == 1
        await pilot.press("ctrl+s")
        await idle(app, pilot)
        sessions = list_sessions(core.store)
        assert len(sessions) == 1
        s = sessions[0]
        assert (s.date, s.facility, s.reference_marker) == ("2026-01-15", "Lab A", "REF")
        assert s.air_density == pytest.approx(expected)
        assert [(t.name, t.offset) for t in s.targets] == [("near", (2.0, 6.0, 0.76))]
        assert app.screen.__class__.__name__ == "SessionsScreen"
        assert app.screen.query_one("#sessions", DataTable).row_count == 1


async def test_session_without_target_is_refused_and_app_stays(core, tmp_path):
    app = make_app(core, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("2", "n")
        await pilot.pause()
        await pilot.press("ctrl+s")
        await idle(app, pilot)
        assert list_sessions(core.store) == []
        assert app.screen.__class__.__name__ == "SessionForm"
        assert any(n.severity == "error" and "target" in n.message for n in app._notifications)


@needs_import
async def test_reference_marker_picked_from_sample_capture(core, tmp_path):
    sample = demo_files("s1_alex_wrist_near_01.*")[0]
    app = make_app(core, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("2", "n")
        await pilot.pause()
        app.screen.query_one("#s-sample", Input).value = str(sample)
        await pilot.press("ctrl+l")
        await idle(app, pilot)
        markers = app.screen.query_one("#s-markers")
        assert markers.option_count >= 4  # three puck markers and the reference
        await pilot.press("enter")  # the stillest marker is highlighted first
        await pilot.pause()
        assert app.screen.query_one("#s-ref", Input).value == "REF"


@needs_import
async def test_import_demo_captures_and_see_results(seeded, captures_dir, tmp_path):
    app = make_app(seeded, tmp_path, start_dir=captures_dir)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("3")
        await idle(app, pilot)
        screen = app.screen
        screen.query_one("FilePicker").add(captures_dir)  # a whole folder: its three captures
        screen.query_one("ShotAssignment").select(session_id=1, player="Alex Tremblay", shot_type="wrist",
                                                  target="near")
        await pilot.pause()
        await pilot.press("ctrl+r")
        await idle(app, pilot)
        table = screen.query_one("#import-outcomes", DataTable)
        assert table.row_count == 3
        statuses = [str(table.get_row_at(i)[1]) for i in range(3)]
        assert set(statuses) <= {"ok", "excluded"}
        assert screen.query_one("#import-progress").percentage == 1.0
        shots = list_shots(seeded.store, session_id=1)
        assert len(shots) == 3
        assert {s.original_name for s in shots} == {p.name for p in captures_dir.iterdir()}
        for i, s in enumerate(shots):  # each ok row shows the stored impact
            if s.status == "ok":
                assert f"{s.prediction['x_cm']:+.1f}" in str(table.get_row_at(i)[3])


@needs_import
async def test_bad_file_among_good_ones_is_reported_and_app_stays_alive(seeded, tmp_path):
    bad = tmp_path / "broken.csv"
    bad.write_text("this is not,a capture\n1,2\n")
    good = demo_files("s1_alex_wrist_near_01.*")[0]
    app = make_app(seeded, tmp_path, start_dir=tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("3")
        await idle(app, pilot)
        picker = app.screen.query_one("FilePicker")
        picker.add(bad)
        picker.add(good)
        app.screen.query_one("ShotAssignment").select(session_id=1, player="Alex Tremblay", shot_type="wrist",
                                                      target="near")
        await pilot.press("ctrl+r")
        await idle(app, pilot)
        table = app.screen.query_one("#import-outcomes", DataTable)
        rows = [table.get_row_at(i) for i in range(table.row_count)]
        assert [str(r[1]) for r in rows][0] == "error"
        assert table.value(0, "file") == "broken.csv" and table.value(0, "result")
        assert str(rows[1][1]) in ("ok", "excluded")
        assert any(n.severity == "error" and "broken.csv" in n.message for n in app._notifications)
        assert len(list_shots(seeded.store)) == 1
        # still alive and responsive: switch screens and back
        await pilot.press("5")
        await idle(app, pilot)
        assert app.screen.query_one("#shots", DataTable).row_count == 1


async def test_import_without_choices_warns(seeded, tmp_path):
    app = make_app(seeded, tmp_path, start_dir=tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("3")
        await idle(app, pilot)
        await pilot.press("ctrl+r")
        await pilot.pause()
        assert any("Choose capture files" in n.message for n in app._notifications)


@needs_import
async def test_shots_table_and_shot_view(imported, tmp_path):
    shots = list_shots(imported.store, session_id=1)
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("5")
        await idle(app, pilot)
        table = app.screen.query_one("#shots", DataTable)
        assert table.row_count == len(shots) == 11
        first_ok = next(i for i, s in enumerate(shots) if s.status == "ok")
        s = shots[first_ok]
        assert table.value(first_ok, "speed") == f"{s.launch['speed_mps']:.1f}"
        assert table.value(first_ok, "x") == f"{s.prediction['x_cm']:.1f}"
        assert table.value(first_ok, "z") == f"{s.prediction['z_cm']:.1f}"
        shown = dict(zip([c.key for c in table.shown], table.get_row_at(first_ok)))
        assert shown["x"] == f"{s.prediction['x_cm']:.1f}" and str(shown["status"]) == "ok"
        table.move_cursor(row=first_ok)
        await pilot.press("enter")
        await idle(app, pilot)
        assert app.screen.__class__.__name__ == "ShotScreen"
        traj = app.screen.query_one("TrajectoryView")
        assert traj.position is not None and len(traj.position) > 10
        # the flown trajectory ends at the target plane, at the stored impact
        centre = s.prediction["target_centre_m"]
        end = traj.position[-1]
        assert end[1] == pytest.approx(centre[1], abs=0.01)
        assert 100 * (end[0] - centre[0]) == pytest.approx(s.prediction["x_cm"], abs=1.0)
        face = app.screen.query_one("TargetFace")
        assert face.highlight == s.id
        assert any(m.shot_id == s.id for m in face.marks)
        await pilot.press("escape")
        await pilot.pause()
        assert app.screen.__class__.__name__ == "ShotsScreen"


@needs_import
async def test_generate_report_and_show_metrics(imported, tmp_path):
    from puckapp.report.build import accuracy_cells

    cells = accuracy_cells(imported.store, "Alex Tremblay", 1)
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("6")
        await idle(app, pilot)
        app.screen.select(player="Alex Tremblay", session_id=1)
        await idle(app, pilot)
        table = app.screen.query_one("#r-metrics", DataTable)
        assert len(table.columns) == 1 + len(cells)
        radial = table.get_row_at(2)
        assert radial[0].startswith("Mean radial")
        assert radial[1] == f"{cells[0].mean_radial_cm:.1f}"
        await pilot.press("g")
        await idle(app, pilot)
        pdfs = list((tmp_path / "reports").glob("*.pdf"))
        assert len(pdfs) == 1 and pdfs[0].stat().st_size > 1000
        assert pdfs[0].read_bytes()[:4] == b"%PDF"
        assert str(pdfs[0]) in _text(app.screen.query_one("#r-status", Static))


async def test_report_for_player_without_shots_is_an_error_notification(seeded, tmp_path):
    app = make_app(seeded, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("6")
        await idle(app, pilot)
        app.screen.select(player="Alex Tremblay")
        await idle(app, pilot)
        await pilot.press("g")
        await idle(app, pilot)
        assert any(n.severity == "error" and "nothing to report" in n.message for n in app._notifications)
        assert not (tmp_path / "reports").exists() or not list((tmp_path / "reports").glob("*.pdf"))


async def test_watch_missing_folder_is_an_error_not_a_crash(seeded, tmp_path):
    app = make_app(seeded, tmp_path, start_dir=tmp_path / "nope")
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("4")
        await idle(app, pilot)
        app.screen.query_one("ShotAssignment").select(session_id=1, player="Alex Tremblay", shot_type="wrist",
                                                      target="near")
        await pilot.press("ctrl+r")
        await pilot.pause()
        assert not app.screen.watching
        assert any(n.severity == "error" and "not a folder" in n.message for n in app._notifications)


async def test_help_screen_and_command_palette(core, tmp_path):
    app = make_app(core, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("question_mark")
        await pilot.pause()
        assert app.screen.__class__.__name__ == "HelpModal"
        await pilot.press("escape")
        await pilot.pause()
        await pilot.press("ctrl+p")
        await pilot.pause()
        await pilot.press(*"new session")
        await pilot.pause(0.3)
        await pilot.press("enter")
        await idle(app, pilot)
        assert app.screen.__class__.__name__ == "SessionForm"


async def test_number_keys_switch_screens(core, tmp_path):
    app = make_app(core, tmp_path, start_dir=tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        seen = []
        for key in "234561":
            await pilot.press(key)
            await idle(app, pilot)
            seen.append(app.screen.__class__.__name__)
        assert seen == ["SessionsScreen", "ImportScreen", "WatchScreen", "ShotsScreen", "ReportsScreen",
                        "PlayersScreen"]


def test_tui_command_with_unusable_data_dir_is_a_one_line_error(tmp_path, capsys):
    from puckapp.cli.main import main

    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["tui", "--data", str(blocker)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("puckapp: error:") and "not a directory" in err


@needs_import
async def test_rerun_with_magnus_from_the_command_palette(imported, tmp_path):
    before = {s.id: s.prediction["x_cm"] for s in list_shots(imported.store, session_id=1) if s.status == "ok"}
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("ctrl+p")
        await pilot.pause()
        await pilot.press(*"re-run all shots with the Magnus")
        await pilot.pause(0.3)
        await pilot.press("enter")
        await idle(app, pilot)
        after = {s.id: s for s in list_shots(imported.store, session_id=1) if s.status == "ok"}
        assert set(after) == set(before)
        for sid, shot in after.items():
            assert shot.model_options["magnus"] is True
            # the imported demo shots are left-handed: Magnus moves them left
            assert shot.prediction["x_cm"] < before[sid]
        assert any("Magnus" in n.message for n in app._notifications)
