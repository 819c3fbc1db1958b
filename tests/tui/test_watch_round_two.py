"""Training day, round two (issue 20): a shot belongs to whoever was up when its file was first seen,
watch never moves to another session by itself, screen keys work with a drop-down focused, a burst
of keys leaves the header's player as the one who gets the next file, and the last shot is
excluded or reassigned with one key plus a choice. Waits are on conditions, never on durations."""

from __future__ import annotations

import asyncio
import shutil
import threading

from textual.widgets import Select

from puckapp.store import TargetSpec, add_player, create_session, delete_session, get_shot, list_shots
from puckapp.tui.components.quick import COMMON_REASONS, filter_names
from tests.tui.conftest import demo_files, idle, make_app, needs_import, until

pytestmark = needs_import

LONG = "Maximiliano-Alejandro de la Cruz Fernández"


def _text(widget) -> str:
    r = widget.render()
    return getattr(r, "plain", str(r))


def badge(app) -> str:
    return _text(app.screen.query_one("WatchBadge"))


def header_player(app) -> str:
    """The player the header says the next file goes to."""
    text = badge(app)
    return text.split("next file → ", 1)[1].split(" · ", 1)[0]


def record_notes(app) -> list[str]:
    """Every notification's text, as it is made."""
    notes: list[str] = []
    notify = app.notify

    def keep(message, *args, **kwargs):
        notes.append(str(message))
        return notify(message, *args, **kwargs)
    app.notify = keep
    return notes


def screen_name(app) -> str:
    return app.screen.__class__.__name__


async def watch_as(app, pilot, player="Alex Tremblay", session_id=1):
    await pilot.press("4")
    await idle(app, pilot)
    screen = app.screen
    screen.query_one("ShotAssignment").select(session_id=session_id, player=player, shot_type="wrist",
                                              target="near")
    await pilot.pause()
    await pilot.press("ctrl+r")
    await until(pilot, lambda: screen.watching, timeout=20)
    return screen


def copy_in(folder, pattern, name):
    dst = folder / name
    shutil.copy(demo_files(pattern)[0], dst)
    return dst


def players(core):
    add_player(core.store, "Sam Okafor", "R")
    add_player(core.store, "李小龍", "R")
    add_player(core.store, LONG, "L")


async def test_a_file_first_seen_under_a_and_finished_after_a_switch_to_b_is_stored_on_a(seeded, tmp_path):
    players(seeded)
    folder = tmp_path / "incoming"
    folder.mkdir()
    src = demo_files("s1_alex_wrist_near_02.tsv")[0]
    lines = src.read_bytes().splitlines(keepends=True)
    app = make_app(seeded, tmp_path, start_dir=folder, watch_settle_s=1.0)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await watch_as(app, pilot)
        take = folder / "F08.tsv"
        take.write_bytes(b"".join(lines[: len(lines) // 2]))  # Alex is up when it starts landing
        await until(pilot, lambda: "F08.tsv" in screen.seen, timeout=20)
        assert screen.seen["F08.tsv"].assignment.player == "Alex Tremblay"
        screen.query_one("#a-player", Select).value = "Sam Okafor"  # the switch, while F08 still settles
        await until(pilot, lambda: "next file → Sam Okafor" in badge(app))
        status = _text(screen.query_one("#watch-status"))
        assert "F08.tsv, still settling, keeps Alex Tremblay" in status, status
        with open(take, "ab") as fh:
            fh.write(b"".join(lines[len(lines) // 2:]))
        await until(pilot, lambda: any(s.status == "ok" for s in list_shots(seeded.store)), timeout=40)
        copy_in(folder, "s1_alex_wrist_near_03.*", "F09" + demo_files("s1_alex_wrist_near_03.*")[0].suffix)
        await until(pilot, lambda: len([s for s in list_shots(seeded.store) if s.status == "ok"]) == 2, timeout=40)
        stored = {s.original_name: s.player for s in list_shots(seeded.store) if s.status == "ok"}
        assert stored["F08.tsv"] == "Alex Tremblay"  # first seen under Alex: stays Alex's
        assert [p for n, p in stored.items() if n.startswith("F09")] == ["Sam Okafor"]


async def test_deleting_the_watched_session_stops_watch_and_files_wait(seeded, tmp_path):
    create_session(seeded.store, date="2026-11-15", facility="Second rink", reference_marker="REF",
                   targets=[TargetSpec("near", (2.0, 6.0, 0.76))])
    folder = tmp_path / "incoming"
    folder.mkdir()
    app = make_app(seeded, tmp_path, start_dir=folder)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await watch_as(app, pilot, session_id=2)
        assert "session 2" in badge(app)
        seeded.run(delete_session, 2)  # Sessions, d, y (or another process)
        await until(pilot, lambda: screen.state == "off", timeout=20)
        assert "session 2 was deleted" in badge(app) and "watch stopped" in badge(app)
        assert "session 2 was deleted" in _text(screen.query_one("#watch-status"))
        copy_in(folder, "s1_alex_wrist_near_01.*", "after.c3d")
        await pilot.press("2")
        await idle(app, pilot)
        await pilot.press("4")
        await idle(app, pilot)
        await pilot.pause(1.0)  # (a watcher, if one still ran, would have taken the file by now)
        assert list_shots(seeded.store) == []  # nothing went to session 1
        assert screen.query_one("#a-session", Select).value is Select.NULL  # not moved to session 1
        assert not screen.watching


async def test_with_a_drop_down_focused_a_screen_key_acts(seeded, tmp_path):
    folder = tmp_path / "incoming"
    folder.mkdir()
    app = make_app(seeded, tmp_path, start_dir=folder)
    notes = record_notes(app)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await watch_as(app, pilot)
        screen.query_one("#a-player", Select).focus()
        await pilot.press("p")  # pause, with the Player drop-down focused
        await until(pilot, lambda: screen.state == "paused", timeout=20)
        await pilot.press("5")
        await idle(app, pilot)
        assert screen_name(app) == "ShotsScreen"
        app.screen.query_one("#shots-session", Select).focus()
        await pilot.press("6")
        await idle(app, pilot)
        assert screen_name(app) == "ReportsScreen"
        app.screen.query(Select).first().focus()
        await pilot.press("g")  # the player PDF, with a drop-down focused
        await idle(app, pilot)
        await until(pilot, lambda: notes, timeout=20)  # the report was made, or why not


async def test_a_burst_of_keys_while_files_land_leaves_the_headers_player_getting_the_next_file(seeded, tmp_path):
    players(seeded)
    folder = tmp_path / "incoming"
    folder.mkdir()
    app = make_app(seeded, tmp_path, start_dir=folder)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await watch_as(app, pilot)
        screen.query_one("#a-player", Select).focus()
        files = demo_files("s1_alex_wrist_near_0[4-8]*")

        def land() -> None:
            for i, f in enumerate(files):
                shutil.copy(f, folder / f"burst_{i}{f.suffix}")
                threading.Event().wait(0.04)
        lander = threading.Thread(target=land)
        lander.start()
        for key in ("enter", "down", "down", "enter", "enter", "up", "enter", "n", "n", "b"):
            await pilot.press(key)
            await asyncio.sleep(0.02)
        lander.join()
        await until(pilot, lambda: len(list_shots(seeded.store)) == len(files), timeout=60)
        await pilot.pause()
        shown = header_player(app)
        assert shown == screen.query_one("#a-player", Select).value
        assert shown == screen.box.get().player
        copy_in(folder, "s1_alex_wrist_near_09.*", "next" + demo_files("s1_alex_wrist_near_09.*")[0].suffix)
        await until(pilot, lambda: len(list_shots(seeded.store)) == len(files) + 1, timeout=40)
        newest = max(list_shots(seeded.store), key=lambda s: s.id)
        assert newest.original_name.startswith("next") and newest.player == shown


async def test_excluding_and_reassigning_the_last_shot_take_one_key_plus_a_choice(seeded, tmp_path):
    players(seeded)
    folder = tmp_path / "incoming"
    folder.mkdir()
    app = make_app(seeded, tmp_path, start_dir=folder)
    notes = record_notes(app)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await watch_as(app, pilot)
        copy_in(folder, "s1_alex_wrist_near_01.*", "e05" + demo_files("s1_alex_wrist_near_01.*")[0].suffix)
        await until(pilot, lambda: screen.last_shot is not None, timeout=40)
        shot_id = screen.last_shot.id
        await pilot.press("x")  # exclude: a quick pick of common reasons
        await until(pilot, lambda: screen_name(app) == "ListPick")
        await pilot.press("1")  # the first common reason
        await until(pilot, lambda: get_shot(seeded.store, shot_id).excluded_by_staff, timeout=20)
        assert get_shot(seeded.store, shot_id).manual_exclusion == COMMON_REASONS[0]
        await until(pilot, lambda: any(n.startswith("Shot") and "(e05." in n for n in notes))  # case kept
        await until(pilot, lambda: "EXCLUDED" in _text(screen.query_one("#watch-last")))
        await pilot.press("i")  # include it again
        await until(pilot, lambda: not get_shot(seeded.store, shot_id).excluded_by_staff, timeout=20)
        await pilot.press("a")  # reassign: type to filter, any script
        await until(pilot, lambda: screen_name(app) == "ListPick")
        await pilot.press("李")
        await pilot.pause()
        assert app.screen.shown() == ["李小龍"]
        await pilot.press("enter")
        await until(pilot, lambda: get_shot(seeded.store, shot_id).player == "李小龍", timeout=30)


async def test_next_and_previous_player_follow_the_shooting_order(seeded, tmp_path):
    players(seeded)
    app = make_app(seeded, tmp_path, start_dir=tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        screen = await watch_as(app, pilot)
        await pilot.press("o")  # the shooting order: tick in order
        await until(pilot, lambda: screen_name(app) == "OrderModal")
        sel = app.screen.query_one("SelectionList")
        for name in ("Sam Okafor", "李小龍", "Alex Tremblay"):
            sel.select(name)
        await pilot.press("ctrl+s")
        await until(pilot, lambda: screen_name(app) == "WatchScreen")
        assert app.settings["shooting_order"]["1"] == ["Sam Okafor", "李小龍", "Alex Tremblay"]
        await pilot.press("n")
        await until(pilot, lambda: screen.box.get().player == "Sam Okafor")
        await pilot.press("n")
        await until(pilot, lambda: screen.box.get().player == "李小龍")
        assert header_player(app) == "李小龍"
        await pilot.press("b", "b")
        await until(pilot, lambda: screen.box.get().player == "Alex Tremblay")
        await pilot.press("u")  # the players' screen URL and how to start it
        await pilot.pause()
        status = _text(screen.query_one("#watch-status"))
        assert "http://127.0.0.1:8765/session/1" in status and "puckapp display --session 1" in status


async def test_the_shots_screen_follows_the_watched_session_and_opens_on_the_newest_shot(imported, tmp_path):
    create_session(imported.store, date="2026-11-15", facility="Second rink", reference_marker="REF",
                   targets=[TargetSpec("near", (2.0, 6.0, 0.76))])
    folder = tmp_path / "incoming"
    folder.mkdir()
    app = make_app(imported, tmp_path, start_dir=folder)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("5")
        await idle(app, pilot)
        app.screen.query_one("#shots-session", Select).value = 2
        await idle(app, pilot)
        await watch_as(app, pilot, session_id=1)
        await pilot.press("5")
        await idle(app, pilot)
        shots_screen = app.screen
        assert shots_screen.query_one("#shots-session", Select).value == 1
        table = shots_screen.query_one("#shots")
        newest = max(s.id for s in list_shots(imported.store, session_id=1))
        assert shots_screen.current().id == newest
        await pilot.press("home")
        assert table.cursor_row == 0
        await pilot.press("end")
        assert table.cursor_row == table.row_count - 1
        assert "x cm" in [c.label.plain.split(" ")[0] + " cm" if c.label.plain.startswith("x") else c.label.plain
                          for c in table.columns.values()]


def test_type_to_filter_works_for_any_script_and_for_prefixes():
    names = ["Alex Tremblay", "Maximiliano Ruiz", LONG, "李小龍", "Zoë Ångström-Łukasz"]
    assert filter_names(names, "max") == ["Maximiliano Ruiz", LONG]
    assert filter_names(names, "Maximiliano-") == [LONG]
    assert filter_names(names, "小") == ["李小龍"]
    assert filter_names(names, "zoe") == ["Zoë Ångström-Łukasz"]
    assert filter_names(names, "angstrom") == ["Zoë Ångström-Łukasz"]
    assert filter_names(names, "") == names
