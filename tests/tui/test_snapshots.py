"""Snapshots of the screens at 80x24 and 200x50 with fixed data (fixed dates, relative paths, no
toasts). The focused field shows in them (accent background, bold).

Update after a deliberate UI change with: python -m pytest tests/tui/test_snapshots.py --snapshot-update
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from textual.widgets import Input

from puckapp.store import add_player
from tests.tui.conftest import demo_files, idle, make_app, needs_import, until

SIZES = [pytest.param((80, 24), id="80x24"), pytest.param((200, 50), id="200x50")]


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    """Run in tmp_path so the relative `captures` start folder is the test's own copy."""
    monkeypatch.chdir(tmp_path)


def _goto(*keys, then=None):
    async def run_before(pilot):
        app = pilot.app
        for k in keys:
            await pilot.press(k)
            await idle(app, pilot)
        if then is not None:
            await then(pilot)
            await idle(app, pilot)
        app.clear_notifications()
        await pilot.pause()
    return run_before


@pytest.mark.parametrize("size", SIZES)
def test_players_screen(snap_compare, seeded, size):
    add_player(seeded.store, "Sam Okafor", "R", "goalie coach's pick")
    add_player(seeded.store, "Élodie Marchand-Villeneuve", "L", "sorts with E")
    assert snap_compare(make_app(seeded), terminal_size=size, run_before=_goto())


@pytest.mark.parametrize("size", SIZES)
def test_sessions_screen_with_target_sketch(snap_compare, seeded, size):
    assert snap_compare(make_app(seeded), terminal_size=size, run_before=_goto("2"))


@pytest.mark.parametrize("size", SIZES)
def test_new_session_form(snap_compare, core, size):
    async def fill(pilot):
        s = pilot.app.screen
        for wid, value in (("#s-facility", "Lab A"), ("#temperature", "15"), ("#humidity", "40"),
                           ("#pressure", "101325"), ("#s-ref", "REF")):
            s.query_one(wid, Input).value = value
        s.query_one("#t-name", Input).value = "near"
        s.query_one("#t-dx", Input).value = "2"
        s.query_one("#t-dy", Input).value = "6"
        s.query_one("#t-dz", Input).value = "0.76"
        await pilot.pause()
        await pilot.press("ctrl+t")
        s.query_one("#t-name", Input).value = "far"
        s.query_one("#t-dx", Input).value = "2"
        s.query_one("#t-dy", Input).value = "13.5"
        s.query_one("#t-dz", Input).value = ""
        await pilot.pause()
        s.query_one("#t-dz", Input).focus()  # the focused field, an empty one with its dim example
    assert snap_compare(make_app(core), terminal_size=size, run_before=_goto("2", "n", then=fill))


@needs_import
@pytest.mark.parametrize("size", SIZES)
def test_import_screen_after_import(snap_compare, seeded, captures_dir, size):
    async def run(pilot):
        s = pilot.app.screen
        s.query_one("FilePicker").add(captures_dir.relative_to(os.getcwd()))
        s.query_one("ShotAssignment").select(session_id=1, player="Alex Tremblay", shot_type="wrist", target="near")
        await pilot.press("ctrl+r")
    assert snap_compare(make_app(seeded), terminal_size=size, run_before=_goto("3", then=run))


@needs_import
@pytest.mark.parametrize("size", SIZES)
def test_watch_screen_while_watching(snap_compare, seeded, tmp_path, size):
    folder = Path("incoming")
    folder.mkdir()

    async def run(pilot):
        await _watch_one(pilot, folder)
        pilot.app.screen.query_one("#watch-toggle").focus()
    assert snap_compare(make_app(seeded, start_dir=folder), terminal_size=size, run_before=_goto("4", then=run))


@needs_import
@pytest.mark.parametrize("size", SIZES)
def test_shots_screen(snap_compare, imported, size):
    assert snap_compare(make_app(imported), terminal_size=size, run_before=_goto("5"))


@needs_import
@pytest.mark.parametrize("size", SIZES)
def test_shot_view(snap_compare, imported, size):
    assert snap_compare(make_app(imported), terminal_size=size, run_before=_goto("5", "enter"))


@needs_import
def test_reports_screen_metrics(snap_compare, imported):
    async def pick(pilot):
        pilot.app.screen.select(player="Alex Tremblay", session_id=1)
    assert snap_compare(make_app(imported), terminal_size=(100, 30), run_before=_goto("6", then=pick))


@pytest.mark.parametrize("size", SIZES)
def test_help_screen(snap_compare, core, size):
    assert snap_compare(make_app(core), terminal_size=size, run_before=_goto("question_mark"))


@needs_import
def test_reports_screen_at_80x24(snap_compare, imported):
    async def pick(pilot):
        pilot.app.screen.select(player="Alex Tremblay", session_id=1)
    assert snap_compare(make_app(imported), terminal_size=(80, 24), run_before=_goto("6", then=pick))


@needs_import
def test_exclude_dialog_on_the_shots_screen(snap_compare, imported):
    async def exclude(pilot):
        screen = pilot.app.screen
        await until(pilot, lambda: screen.current() is not None and screen.current().id == 11)  # the newest
        await pilot.press("x")
        await until(pilot, lambda: pilot.app.screen.__class__.__name__ == "ChoiceModal")
    assert snap_compare(make_app(imported), terminal_size=(80, 24), run_before=_goto("5", then=exclude))


async def _watch_one(pilot, folder: Path, name: str = "take_0001_s1_alex_wrist_near_01.c3d"):
    app = pilot.app
    app.screen.query_one("ShotAssignment").select(session_id=1, player="Alex Tremblay", shot_type="wrist",
                                                  target="near")
    await pilot.pause()
    await pilot.press("ctrl+r")
    await until(pilot, lambda: app.screen.watching, timeout=20)
    shutil.copy(demo_files("s1_alex_wrist_near_01.*")[0], folder / name)
    await until(pilot, lambda: app.screen.query_one("#watch-outcomes").row_count == 1, timeout=30)
    await until(pilot, lambda: app.screen.last_shot is not None, timeout=30)


@needs_import
@pytest.mark.parametrize("key", ["x", "a"])
def test_last_shot_quick_pick_on_the_watch_screen(snap_compare, seeded, key):
    """x: the quick pick of reasons; a: the player list with its type-to-filter."""
    add_player(seeded.store, "李小龍", "R")
    add_player(seeded.store, "Maximiliano-Alejandro de la Cruz Fernández-Villanueva y Ortega", "L")
    folder = Path("incoming")
    folder.mkdir()

    async def run(pilot):
        await _watch_one(pilot, folder)
        await pilot.press(key)
        await until(pilot, lambda: pilot.app.screen.__class__.__name__ == "ListPick")
        ol = pilot.app.screen.query_one("#pick-list")
        await until(pilot, lambda: ol.option_count > 0 and ol.highlighted == 0)
        await until(pilot, lambda: "last:" in str(pilot.app.screen_stack[-2].query_one("#watch-status").render()))
    assert snap_compare(make_app(seeded, start_dir=folder), terminal_size=(80, 24), run_before=_goto("4", then=run))


@needs_import
def test_watch_screen_with_a_long_name_at_80x24(snap_compare, seeded):
    """A long name is cut with an ellipsis in the header; the tabs all show."""
    long = "Maximiliano-Alejandro de la Cruz Fernández-Villanueva y Ortega"
    add_player(seeded.store, long, "L")
    folder = Path("incoming")
    folder.mkdir()

    async def run(pilot):
        app = pilot.app
        app.screen.query_one("ShotAssignment").select(session_id=1, player=long, shot_type="slap", target="far")
        await pilot.pause()
        await pilot.press("ctrl+r")
        await until(pilot, lambda: app.screen.watching, timeout=20)
        await pilot.press("1")
    assert snap_compare(make_app(seeded, start_dir=folder), terminal_size=(80, 24), run_before=_goto("4", then=run))
