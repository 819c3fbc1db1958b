"""Watch mode in the TUI as staff use it: a player change while watching, a capture written in two
halves, files that land while watching is stopped or paused (the backlog), the header indicator on
every screen, quitting while watching. Waits are on conditions, never on durations."""

from __future__ import annotations

import shutil

from textual.widgets import Static

from puckapp.store import list_shots
from tests.tui.conftest import demo_files, idle, make_app, needs_import, until

pytestmark = needs_import


def _text(widget) -> str:
    r = widget.render()
    return getattr(r, "plain", str(r))


def badge(app) -> str:
    return _text(app.screen.query_one("WatchBadge"))


async def start_watching(app, pilot, *, player="Alex Tremblay", answer=None):
    await pilot.press("4")
    await idle(app, pilot)
    screen = app.screen
    screen.query_one("ShotAssignment").select(session_id=1, player=player, shot_type="wrist", target="near")
    await pilot.pause()
    await pilot.press("ctrl+r")
    if answer is not None:
        await until(pilot, lambda: app.screen.__class__.__name__ == "ConfirmModal", timeout=20)
        await pilot.press(answer)
    await until(pilot, lambda: screen.watching, timeout=20)
    return screen


def copy_in(folder, pattern, name=None):
    src = demo_files(pattern)[0]
    dst = folder / (name or src.name)
    shutil.copy(src, dst)
    return dst


async def test_a_player_change_while_watching_goes_to_the_new_player(seeded, tmp_path):
    from puckapp.store import add_player

    add_player(seeded.store, "Sam Okafor", "R")
    folder = tmp_path / "incoming"
    folder.mkdir()
    app = make_app(seeded, tmp_path, start_dir=folder)
    async with app.run_test(size=(100, 30)) as pilot:
        screen = await start_watching(app, pilot)
        assert "next file → Alex Tremblay · wrist · near · session 1" in badge(app)
        table = screen.query_one("#watch-outcomes")
        first = copy_in(folder, "s1_alex_wrist_near_01.*")
        await until(pilot, lambda: table.row_count == 1, timeout=30)
        # the player select changes while watching: the screen says it applies from the next file
        screen.query_one("ShotAssignment").select(player="Sam Okafor")
        await until(pilot, lambda: "From the next file" in _text(screen.query_one("#watch-status", Static)))
        assert "Sam Okafor" in _text(screen.query_one("#watch-status", Static))
        await until(pilot, lambda: "next file → Sam Okafor · wrist · near · session 1" in badge(app))
        second = copy_in(folder, "s1_alex_wrist_near_02.*")
        await until(pilot, lambda: table.row_count == 2, timeout=30)
        shots = {s.original_name: s.player for s in list_shots(seeded.store)}
        assert shots == {first.name: "Alex Tremblay", second.name: "Sam Okafor"}
        # each row shows where its file went: what the screen shows is where the shot is
        assert [table.value(i, "to") for i in range(2)] == ["Alex Tremblay · wrist · near",
                                                            "Sam Okafor · wrist · near"]
        await pilot.press("ctrl+r")
        await until(pilot, lambda: screen.state == "off", timeout=20)
        assert app.watch_state == "off" and badge(app) == ""


async def test_a_capture_written_in_two_halves_3s_apart_ends_as_one_ok_shot(seeded, tmp_path):
    folder = tmp_path / "incoming"
    folder.mkdir()
    src = demo_files("s1_alex_wrist_near_02.tsv")[0]
    lines = src.read_bytes().splitlines(keepends=True)
    app = make_app(seeded, tmp_path, start_dir=folder)
    async with app.run_test(size=(100, 30)) as pilot:
        screen = await start_watching(app, pilot)
        table = screen.query_one("#watch-outcomes")
        take = folder / "take_12.tsv"
        take.write_bytes(b"".join(lines[: len(lines) // 2]))
        await pilot.pause(3.0)  # the exporter pauses for 3 s (longer than the settle time)
        with open(take, "ab") as fh:
            fh.write(b"".join(lines[len(lines) // 2:]))
        await until(pilot, lambda: any(s.status == "ok" for s in list_shots(seeded.store)), timeout=30)
        await until(pilot, lambda: table.row_count == 2)
        shots = list_shots(seeded.store)
        assert [(s.original_name, s.status) for s in shots] == [("take_12.tsv", "ok")]
        statuses = [str(table.value(i, "status")) for i in range(table.row_count)]
        assert statuses == ["error", "ok"]  # the half file failed, was reported once, then retried
        assert "retried when the file changes" in table.value(0, "result")


async def test_files_added_while_stopped_come_back_as_the_backlog(seeded, tmp_path):
    folder = tmp_path / "incoming"
    folder.mkdir()
    app = make_app(seeded, tmp_path, start_dir=folder)
    async with app.run_test(size=(100, 30)) as pilot:
        screen = await start_watching(app, pilot)
        await pilot.press("ctrl+r")  # stop
        await until(pilot, lambda: screen.state == "off", timeout=20)
        a = copy_in(folder, "s1_alex_wrist_near_03.*")
        b = copy_in(folder, "s1_alex_wrist_near_05.*")
        await pilot.press("ctrl+r")  # start again: the two files are listed and offered
        await until(pilot, lambda: app.screen.__class__.__name__ == "ConfirmModal", timeout=20)
        question = _text(app.screen.query_one(".question"))
        assert "2 capture file(s)" in question and a.name in question and b.name in question
        await pilot.press("y")
        await until(pilot, lambda: len(list_shots(seeded.store)) == 2, timeout=30)
        assert {s.original_name for s in list_shots(seeded.store)} == {a.name, b.name}

        # paused: files landing now wait; resuming lists them; declined, they are left alone
        await pilot.press("p")
        await until(pilot, lambda: screen.state == "paused", timeout=20)
        assert "watch paused" in badge(app)
        c = copy_in(folder, "s1_alex_wrist_near_06.*")
        await pilot.press("p")
        await until(pilot, lambda: app.screen.__class__.__name__ == "ConfirmModal", timeout=20)
        assert c.name in _text(app.screen.query_one(".question"))
        await pilot.press("n")
        await until(pilot, lambda: screen.watching, timeout=20)
        d = copy_in(folder, "s1_alex_wrist_near_07.*")
        await until(pilot, lambda: len(list_shots(seeded.store)) == 3, timeout=30)
        assert {s.original_name for s in list_shots(seeded.store)} == {a.name, b.name, d.name}


async def test_the_watch_indicator_is_on_every_screen_and_quitting_asks(seeded, tmp_path):
    folder = tmp_path / "incoming"
    folder.mkdir()
    app = make_app(seeded, tmp_path, start_dir=folder)
    async with app.run_test(size=(80, 24)) as pilot:
        await start_watching(app, pilot)
        for key in "123564":
            await pilot.press(key)
            await idle(app, pilot)
            assert "next file → Alex Tremblay · wrist · near · session 1" in badge(app), key
        await pilot.press("2", "n")  # a form has it too
        await until(pilot, lambda: app.screen.__class__.__name__ == "SessionForm")
        assert "next file → Alex Tremblay" in badge(app)
        await pilot.press("escape")
        await until(pilot, lambda: app.screen.__class__.__name__ == "SessionsScreen")
        await pilot.press("q")
        await until(pilot, lambda: app.screen.__class__.__name__ == "ConfirmModal")
        assert "Quit and stop watching?" in _text(app.screen.query_one(".question"))
        await pilot.press("n")
        await pilot.pause()
        assert app.is_running and app.watch_state == "on"
        await pilot.press("q")
        await until(pilot, lambda: app.screen.__class__.__name__ == "ConfirmModal")
        await pilot.press("y")
        await until(pilot, lambda: not app.is_running or app._exit_renderables is not None, timeout=10)
