"""The TUI without surprises: keys typed in fields stay text, help scrolls and lists every binding,
forms ask before throwing changes away, dialogs keep what was typed on an error, choices are
remembered, and staff can correct sessions and shots (edit, copy, reassign, exclude, delete, undo)."""

from __future__ import annotations

import pytest
from textual.widgets import Input, Select, Static

from puckapp.store import (
    TargetSpec,
    add_player,
    create_session,
    get_session,
    get_shot,
    list_players,
    list_sessions,
    list_shots,
)
from tests.tui.conftest import idle, make_app, needs_import, until


def _text(widget) -> str:
    r = widget.render()
    return getattr(r, "plain", str(r))


def screen_name(app) -> str:
    return app.screen.__class__.__name__


async def test_digits_typed_into_fields_stay_text(seeded, tmp_path):
    app = make_app(seeded, tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("2", "n")
        await until(pilot, lambda: screen_name(app) == "SessionForm")
        form = app.screen
        form.query_one("#t-dy", Input).focus()
        await pilot.press("6", ".", "5")
        await pilot.pause()
        assert form.query_one("#t-dy", Input).value == "6.5" and screen_name(app) == "SessionForm"
        # even with a button or the targets table focused, digits on a form never switch screens
        form.query_one("#add-target").focus()
        await pilot.press("3", "6", "q")
        await pilot.pause()
        assert screen_name(app) == "SessionForm" and app.is_running
        # tabbing into a field keeps its text: the next key is added, not a replacement
        form.query_one("#s-facility", Input).value = "Rink"
        form.query_one("#s-date", Input).focus()
        await pilot.press("tab")
        await pilot.press(*" 2")
        await pilot.pause()
        assert form.query_one("#s-facility", Input).value == "Rink 2"
        form.query_one("#s-facility", Input).value = ""
        form.query_one("#t-dy", Input).value = ""
        await pilot.press("escape")
        await pilot.pause()
        if screen_name(app) == "ConfirmModal":  # the form kept a change (discard it)
            await pilot.press("y")
        await until(pilot, lambda: screen_name(app) == "SessionsScreen")
        # a main screen: a path typed into an input stays put; a closed drop-down leaves the keys to the screen
        await pilot.press("4")
        await idle(app, pilot)
        folder = app.screen.query_one("#watch-folder", Input)
        folder.value = ""
        folder.focus()
        await pilot.press(*"/data/2026/5")
        await pilot.pause()
        assert folder.value == "/data/2026/5" and screen_name(app) == "WatchScreen"
        app.screen.query_one("#a-session", Select).focus()
        await pilot.press("enter")  # an open drop-down takes typed keys (it searches)
        await pilot.pause()
        assert app.screen.query_one("#a-session", Select).expanded
        await pilot.press("1", "p")
        await pilot.pause()
        assert screen_name(app) == "WatchScreen" and app.is_running and app.screen.state == "off"
        await pilot.press("escape")
        await pilot.pause()
        assert app.focused is app.screen.query_one("#a-session", Select)
        await pilot.press("1")  # closed, focused drop-down: the digit switches screens
        await idle(app, pilot)
        assert screen_name(app) == "PlayersScreen"


async def test_help_scrolls_and_lists_every_binding(core, tmp_path):
    from puckapp.tui.help import help_rows, help_text, key_label, sections

    text = help_text()
    for where, cls in sections():  # every binding of every screen, widget and dialog is listed
        for b in cls.BINDINGS:
            key, desc = (b.key, b.description) if hasattr(b, "key") else (b[0], b[2] if len(b) > 2 else "")
            if key == "ctrl+c":
                continue
            assert f"| {key_label(key)} | {where} | {desc or b.action} |" in text, (where, key)
    assert len(help_rows()) > 40
    app = make_app(core, tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("question_mark")
        await until(pilot, lambda: screen_name(app) == "HelpModal")
        assert app.screen.rows == help_rows()  # the dialog shows exactly the rows checked above
        box = app.screen.query_one("#help-scroll")
        await until(pilot, lambda: box.max_scroll_y > 0)
        assert box.scroll_y == 0
        await pilot.press("down")
        await until(pilot, lambda: box.scroll_y >= 1)
        await pilot.press("pagedown")
        await until(pilot, lambda: box.scroll_y > 5)
        await pilot.press("end")
        await until(pilot, lambda: box.scroll_y == box.max_scroll_y)
        await pilot.press("pageup")
        await until(pilot, lambda: box.scroll_y < box.max_scroll_y)
        await pilot.press("home")
        await until(pilot, lambda: box.scroll_y == 0)
        await pilot.press("escape")
        await until(pilot, lambda: screen_name(app) == "PlayersScreen")


async def test_escape_on_a_changed_form_asks_first(seeded, tmp_path):
    app = make_app(seeded, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("2", "n")
        await until(pilot, lambda: screen_name(app) == "SessionForm")
        await pilot.press("escape")  # nothing typed: closes at once
        await until(pilot, lambda: screen_name(app) == "SessionsScreen")
        await pilot.press("n")
        await until(pilot, lambda: screen_name(app) == "SessionForm")
        app.screen.query_one("#s-facility", Input).focus()
        await pilot.press(*"Lab B")
        await pilot.press("escape")
        await until(pilot, lambda: screen_name(app) == "ConfirmModal")
        assert "Discard" in _text(app.screen.query_one(".question"))
        await pilot.press("n")  # keep editing: the form is back with what was typed
        await until(pilot, lambda: screen_name(app) == "SessionForm")
        assert app.screen.query_one("#s-facility", Input).value == "Lab B"
        await pilot.press("escape")
        await until(pilot, lambda: screen_name(app) == "ConfirmModal")
        await pilot.press("y")
        await until(pilot, lambda: screen_name(app) == "SessionsScreen")
        assert len(list_sessions(seeded.store)) == 1
        # the player dialog too
        await pilot.press("1", "a")
        await until(pilot, lambda: screen_name(app) == "PlayerModal")
        await pilot.press(*"Jo")
        await pilot.press("escape")
        await until(pilot, lambda: screen_name(app) == "ConfirmModal")
        await pilot.press("y")
        await until(pilot, lambda: screen_name(app) == "PlayersScreen")


async def test_an_error_in_a_dialog_keeps_what_was_typed(seeded, tmp_path):
    app = make_app(seeded, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await idle(app, pilot)
        await pilot.press("a")
        await until(pilot, lambda: screen_name(app) == "PlayerModal")
        await pilot.press(*"alex tremblay")
        await pilot.press("ctrl+s")
        await until(pilot, lambda: "already exists" in _text(app.screen.query_one("#player-error", Static)))
        assert screen_name(app) == "PlayerModal"
        assert app.screen.query_one("#player-name", Input).value == "alex tremblay"
        app.screen.query_one("#player-name", Input).value = "Élodie Roy"
        await pilot.press("ctrl+s")
        await until(pilot, lambda: screen_name(app) == "PlayersScreen")
        await idle(app, pilot)
        assert [p.name for p in list_players(seeded.store)] == ["Alex Tremblay", "Élodie Roy"]
        table = app.screen.query_one("#players")
        assert [table.value(i, "name") for i in range(2)] == ["Alex Tremblay", "Élodie Roy"]


async def test_sessions_show_the_density_used_enter_opens_shots_newest_is_default(seeded, tmp_path):
    create_session(seeded.store, date="2026-12-01", facility="Gym", targets=[TargetSpec("wall", (0.0, 4.0, 1.0))])
    app = make_app(seeded, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("2")
        await idle(app, pilot)
        info = _text(app.screen.query_one("#session-info", Static))
        assert "Session 2" in info and "1.2900 kg/m³ (default: no air conditions)" in info  # the newest first
        table = app.screen.query_one("#sessions")
        table.move_cursor(row=1)  # session 1
        await pilot.pause()
        await pilot.press("enter")
        await idle(app, pilot)
        assert screen_name(app) == "ShotsScreen"
        assert app.screen.query_one("#shots-session", Select).value == 1
        await pilot.press("3")
        await idle(app, pilot)
        assert app.screen.query_one("#a-session", Select).value == 1  # remembered: the last one opened


@needs_import
async def test_choices_are_remembered_in_the_data_directory(seeded, tmp_path, captures_dir):
    app = make_app(seeded, tmp_path, start_dir=None)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("3")
        await idle(app, pilot)
        assign = app.screen.query_one("ShotAssignment")
        assert assign.value().session_id == 1  # the newest (here the only) session
        app.screen.query_one("FilePicker").add(captures_dir)
        assign.select(player="Alex Tremblay", shot_type="slap", target="far")
        await pilot.pause()
        await pilot.press("ctrl+r")
        await idle(app, pilot)
        await pilot.press("4")
        await idle(app, pilot)
        app.screen.query_one("#watch-folder", Input).value = str(captures_dir)
        app.screen.query_one("#watch-settle", Input).value = "2.5"
        await pilot.press("ctrl+r")
        await until(pilot, lambda: screen_name(app) == "ConfirmModal" or app.screen.watching, timeout=20)
        if screen_name(app) == "ConfirmModal":
            await pilot.press("n")
        await until(pilot, lambda: app.screen.watching, timeout=20)
        await pilot.press("ctrl+r")
        await until(pilot, lambda: app.screen.state == "off", timeout=20)
        await idle(app, pilot)
    again = make_app(seeded, tmp_path, start_dir=None, watch_settle_s=None)
    async with again.run_test(size=(100, 30)) as pilot:
        await pilot.press("3")
        await idle(again, pilot)
        a = again.screen.query_one("ShotAssignment").value()
        assert (a.session_id, a.player, a.shot_type, a.target) == (1, "Alex Tremblay", "slap", "far")
        assert again.screen.query_one("FilePicker").root == captures_dir.resolve()
        await pilot.press("4")
        await idle(again, pilot)
        assert again.screen.query_one("#watch-folder", Input).value == str(captures_dir.resolve())
        assert again.screen.query_one("#watch-settle", Input).value == "2.5"


@needs_import
async def test_edit_a_session_re_analyses_and_says_how_many(imported, tmp_path):
    before = {s.id: s.prediction for s in list_shots(imported.store) if s.prediction}
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("2")
        await idle(app, pilot)
        await pilot.press("e")
        await until(pilot, lambda: screen_name(app) == "SessionForm")
        await idle(app, pilot)
        form = app.screen
        assert form.query_one("#temperature", Input).value == "0.4"
        assert form.query_one("#targets").row_count == 2
        form.query_one("#temperature", Input).value = "20"
        await pilot.pause()
        await pilot.press("ctrl+s")
        await until(pilot, lambda: screen_name(app) == "SessionsScreen", timeout=30)
        await idle(app, pilot)
        assert any("Re-analysed 11 shot(s)" in n.message for n in app._notifications)
        from puckapp.physics import air_density

        assert get_session(imported.store, 1).air_density == pytest.approx(air_density(20.0, 41.0, 101200.0))
        after = {s.id: s.prediction for s in list_shots(imported.store) if s.prediction}
        assert set(after) == set(before) and all(after[i] != before[i] for i in after)
        # copy its setup into a new session: targets and air come along, today's date
        await pilot.press("c")
        await until(pilot, lambda: screen_name(app) == "SessionForm")
        assert app.screen.query_one("#s-date", Input).value == "2026-01-15"
        assert app.screen.query_one("#temperature", Input).value == "20"
        await pilot.press("ctrl+s")
        await until(pilot, lambda: screen_name(app) == "SessionsScreen")
        await idle(app, pilot)
        new = get_session(imported.store, 2)
        assert [t.name for t in new.targets] == ["near", "far"] and new.n_shots == 0
        assert app.settings["last_session"] == 2


@needs_import
async def test_shots_filter_sort_and_correct_from_the_shot_view(imported, tmp_path):
    add_player(imported.store, "Sam Okafor", "R")
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(120, 34)) as pilot:
        await pilot.press("5")
        await idle(app, pilot)
        screen = app.screen
        table = screen.query_one("#shots")
        assert table.row_count == 11
        screen.query_one("#f-status", Select).value = "excluded"
        await idle(app, pilot)
        excluded = [s for s in list_shots(imported.store) if s.status == "excluded"]
        assert table.row_count == len(excluded) >= 1
        assert table.value(0, "reason").startswith("insufficient data")
        screen.query_one("#f-status", Select).value = "__all__"
        screen.query_one("#f-type", Select).value = "slap"
        await idle(app, pilot)
        assert table.row_count == 2
        screen.query_one("#f-type", Select).value = "__all__"
        await idle(app, pilot)
        screen.sort_by("r")
        await pilot.pause()
        rs = [float(table.value(i, "r")) for i in range(table.row_count) if table.value(i, "r") != "–"]
        assert rs == sorted(rs) and len(rs) >= 5
        screen.sort_by("r")  # again: the other way
        await pilot.pause()
        rs = [float(table.value(i, "r")) for i in range(table.row_count) if table.value(i, "r") != "–"]
        assert rs == sorted(rs, reverse=True)
        screen.sort_by("id")
        await pilot.pause()
        ok = next(s for s in list_shots(imported.store) if s.status == "ok")
        table.move_cursor(row=[int(table.value(i, "id")) for i in range(table.row_count)].index(ok.id))
        await pilot.press("enter")
        await until(pilot, lambda: screen_name(app) == "ShotScreen")
        await idle(app, pilot)
        # reassign to Sam Okafor
        await pilot.press("m")
        await until(pilot, lambda: screen_name(app) == "MoveModal")
        await idle(app, pilot)
        app.screen.query_one("#a-player", Select).value = "Sam Okafor"
        await pilot.pause()
        await pilot.press("ctrl+s")
        await until(pilot, lambda: screen_name(app) == "ShotScreen", timeout=20)
        await idle(app, pilot)
        assert get_shot(imported.store, ok.id).player == "Sam Okafor"
        assert "Sam Okafor" in _text(app.screen.query_one("#shot-info"))
        # exclude by hand with a reason, then include again
        await pilot.press("x")
        await until(pilot, lambda: screen_name(app) == "ChoiceModal")
        await pilot.press("ctrl+s")  # no reason: refused in the dialog
        await until(pilot, lambda: "Give a reason" in _text(app.screen.query_one("#choice-error")))
        await pilot.press(*"stick hit the markers")
        await pilot.press("ctrl+s")
        await until(pilot, lambda: screen_name(app) == "ShotScreen")
        await idle(app, pilot)
        s = get_shot(imported.store, ok.id)
        assert (s.status, s.manual_exclusion) == ("excluded", "stick hit the markers")
        assert "excluded by staff" in _text(app.screen.query_one("#shot-info"))
        await pilot.press("i")
        await idle(app, pilot)
        assert get_shot(imported.store, ok.id).status == "ok"
        # delete: asks, then back to the table without it
        await pilot.press("d")
        await until(pilot, lambda: screen_name(app) == "ConfirmModal")
        await pilot.press("y")
        await until(pilot, lambda: screen_name(app) == "ShotsScreen")
        await idle(app, pilot)
        assert ok.id not in {s.id for s in list_shots(imported.store)}
        assert app.screen.query_one("#shots").row_count == 10


@needs_import
async def test_undo_the_last_import_from_the_import_screen(seeded, tmp_path, captures_dir):
    app = make_app(seeded, tmp_path, start_dir=captures_dir)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("3")
        await idle(app, pilot)
        app.screen.query_one("FilePicker").add(captures_dir)
        app.screen.query_one("ShotAssignment").select(session_id=1, player="Alex Tremblay", shot_type="wrist",
                                                      target="near")
        await pilot.pause()
        await pilot.press("ctrl+r")
        await idle(app, pilot)
        assert len(list_shots(seeded.store)) == 3
        await pilot.press("ctrl+z")
        await until(pilot, lambda: screen_name(app) == "ConfirmModal")
        assert "delete its 3 shot(s)" in _text(app.screen.query_one(".question"))
        await pilot.press("y")
        await idle(app, pilot)
        assert list_shots(seeded.store) == []


@needs_import
async def test_marked_shots_are_reassigned_excluded_and_deleted_together(imported, tmp_path):
    """A watch started under the wrong player: mark the run of shots and fix them in one go."""
    add_player(imported.store, "Sam Okafor", "R")
    shots = list_shots(imported.store)
    slap = {s.id for s in shots if s.shot_type == "slap"}
    app = make_app(imported, tmp_path)
    async with app.run_test(size=(120, 34)) as pilot:
        await pilot.press("5")
        await idle(app, pilot)
        screen = app.screen
        table = screen.query_one("#shots")
        ids = [int(str(table.value(i, "id")).lstrip("✓")) for i in range(table.row_count)]
        start = len(ids) - 3  # the last three rows: wrist and slap shots, so the types are mixed
        table.move_cursor(row=start)
        await pilot.press("space", "space", "space")
        await pilot.pause()
        chosen = ids[start:]
        assert screen.marked == set(chosen) and chosen[-1] in slap
        assert all(str(table.value(ids.index(i), "id")).startswith("✓") for i in chosen)
        assert "3 marked" in _text(screen.query_one("#shots-summary"))
        await pilot.press("m")
        await until(pilot, lambda: screen_name(app) == "MoveModal")
        await idle(app, pilot)
        assert "3 shots" in _text(app.screen.query_one(".dialog-title"))
        app.screen.query_one("#a-player", Select).value = "Sam Okafor"
        await pilot.pause()
        await pilot.press("ctrl+s")
        await until(pilot, lambda: screen_name(app) == "ShotsScreen", timeout=20)
        await idle(app, pilot)
        after = {s.id: s for s in list_shots(imported.store)}
        assert all(after[i].player == "Sam Okafor" for i in chosen)
        assert all(after[i].player == "Alex Tremblay" for i in ids if i not in chosen)
        # each kept its own shot type: only the player was changed in the dialog
        assert {after[i].shot_type for i in chosen} == {s.shot_type for s in shots if s.id in chosen}
        assert screen.marked == set()  # a change clears the marks
        # a marks every shot shown (here: the filter shows Sam's), x excludes them with one reason
        screen.query_one("#f-player", Select).value = "Sam Okafor"
        await idle(app, pilot)
        await pilot.press("a")
        await pilot.pause()
        assert screen.marked == set(chosen)
        await pilot.press("x")
        await until(pilot, lambda: screen_name(app) == "ChoiceModal")
        await pilot.press(*"wrong player")
        await pilot.press("ctrl+s")
        await until(pilot, lambda: screen_name(app) == "ShotsScreen")
        await idle(app, pilot)
        assert {get_shot(imported.store, i).manual_exclusion for i in chosen} == {"wrong player"}
        # and d deletes the marked ones, after asking
        await pilot.press("a")
        await pilot.press("d")
        await until(pilot, lambda: screen_name(app) == "ConfirmModal")
        await pilot.press("y")
        await until(pilot, lambda: screen_name(app) == "ShotsScreen")
        await idle(app, pilot)
        assert not set(chosen) & {s.id for s in list_shots(imported.store)}
        assert len(list_shots(imported.store)) == len(ids) - 3
