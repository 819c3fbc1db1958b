"""The TUI with hostile input (issue 13): a crashing C3D in an import, markup and control characters
in names, facilities, marker labels and file names. The app stays up and shows the text literally."""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

from textual.widgets import DataTable, Static

from puckapp.capture import c3d as c3d_mod
from puckapp.store import TargetSpec, add_player, create_session, list_shots
from puckapp.tui.text import markup_safe, plain
from tests.tui.conftest import demo_files, idle, make_app, needs_import

HOSTILE = Path(__file__).resolve().parents[1] / "fixtures" / "hostile"
MARKUP = ["[bold]x", "[/]", "[$accent]v", "a\\", "[@click=app.quit]q[/]", "[[/]]"]


def _let_through(monkeypatch, bad: Path) -> None:
    """Skip the Python C3D checks for `bad`, so that ezc3d itself reads it (and crashes)."""
    real_layout, real_info = c3d_mod.read_layout, c3d_mod._point_info
    fake = c3d_mod.C3DLayout(84, 4, 4, 4, 0, 120, True, 1024, 240.0, {})
    monkeypatch.setattr(c3d_mod, "read_layout", lambda p, size, **kw: fake if Path(p) == bad else
                        real_layout(p, size, **kw))
    monkeypatch.setattr(c3d_mod, "_point_info", lambda lay, p: (["a", "b", "c", "d"], "mm", 240.0)
                        if lay is fake else real_info(lay, p))


@needs_import
async def test_import_of_a_folder_with_a_crashing_c3d_keeps_the_app_up(seeded, tmp_path, monkeypatch):
    folder = tmp_path / "mixed"
    folder.mkdir()
    good = demo_files("s1_alex_wrist_near_0[1-4].*")
    for f in good:
        shutil.copy(f, folder / f.name)
    bad = folder / "s1_alex_wrist_near_02b.c3d"  # sorts among the good ones
    shutil.copy(HOSTILE / "c3d_byteflip_sigsegv.c3d", bad)
    _let_through(monkeypatch, bad)
    app = make_app(seeded, tmp_path, start_dir=folder)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("3")
        await idle(app, pilot)
        screen = app.screen
        screen.query_one("FilePicker").add(folder)
        screen.query_one("ShotAssignment").select(session_id=1, player="Alex Tremblay", shot_type="wrist",
                                                  target="near")
        await pilot.pause()
        await pilot.press("ctrl+r")
        await idle(app, pilot, timeout=60)
        table = screen.query_one("#import-outcomes", DataTable)
        rows = [table.get_row_at(i) for i in range(table.row_count)]
        assert len(rows) == len(good) + 1
        by_name = {str(r[0]): r for r in rows}
        assert str(by_name[bad.name][1]) == "error" and "the reader crashed" in str(by_name[bad.name][3])
        assert {s.original_name for s in list_shots(seeded.store)} == {f.name for f in good}
        assert app.is_running and screen.query_one("#import-progress").percentage == 1.0
        await pilot.press("1")  # still usable afterwards
        await idle(app, pilot)
        assert app.screen.query_one("#players", DataTable).row_count == 1


async def test_markup_in_names_and_facilities_is_shown_literally(core, tmp_path):
    for i, name in enumerate(MARKUP):
        add_player(core.store, f"{name} {i}", "L", notes=name)
    create_session(core.store, date="2026-11-14", facility="[/]Rink [b]A", reference_marker="[red]",
                   targets=[TargetSpec("[/]", (2.0, 6.0, 0.76))])
    app = make_app(core, tmp_path)
    async with app.run_test(size=(120, 40)) as pilot:
        await idle(app, pilot)
        table = app.screen.query_one("#players", DataTable)
        assert table.row_count == len(MARKUP)
        shown = sorted(table.get_row_at(i)[1] for i in range(table.row_count))
        assert shown == sorted(markup_safe(f"{n} {i}") for i, n in enumerate(MARKUP))
        await pilot.press("2")
        await idle(app, pilot)
        info = str(app.screen.query_one("#session-info", Static).render())
        assert "[/]Rink [b]A" in info and "reference marker [red]" in info and "[/]: c = " in info
        await pilot.press("e")  # the edit dialog's title holds the name
        await pilot.press("1")
        await idle(app, pilot)
        await pilot.press("e")
        await pilot.pause()
        await pilot.press("escape")
        await pilot.pause()
        assert app.is_running


async def test_names_stored_with_control_characters_are_shown_escaped(core, tmp_path):
    add_player(core.store, "Plain", "L")
    conn = sqlite3.connect(core.data_dir / "puckapp.sqlite3")
    conn.execute("INSERT INTO players (name, hand, notes, created_at, name_key) VALUES (?, 'R', '', 'x', 'z')",
                 ("\x1b[31mRed",))
    conn.commit()
    conn.close()
    app = make_app(core, tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await idle(app, pilot)
        table = app.screen.query_one("#players", DataTable)
        cells = [table.get_row_at(i)[1] for i in range(table.row_count)]
        assert "\\x1b\\[31mRed" in cells and not any("\x1b" in c for c in cells)


def test_the_helpers_never_let_markup_or_control_characters_through():
    from rich.text import Text
    from textual.content import Content

    for value in [*MARKUP, "\x1b[2J", "tab\there", "\u202eevil"]:
        for parse in (Content.from_markup, Text.from_markup):
            got = parse(f"[b]{markup_safe(value)}[/b]").plain
            assert "\x1b" not in got and "\u202e" not in got
            assert got == markup_safe(value).replace("\\[", "[")
        assert plain(value).plain == markup_safe(value).replace("\\[", "[").replace("\u29f5", "\\")


@needs_import
async def test_a_damaged_shot_is_left_out_with_a_notification_naming_it(imported, tmp_path):
    import warnings

    shots = list_shots(imported.store, session_id=1)
    victim = shots[2]
    conn = sqlite3.connect(imported.data_dir / "puckapp.sqlite3")
    conn.execute("UPDATE shots SET extra_json = '{\"analysis\": [' WHERE id = ?", (victim.id,))
    conn.commit()
    conn.close()
    app = make_app(imported, tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("default")  # a fresh warnings registry for this test
        async with app.run_test(size=(100, 30)) as pilot:
            await pilot.press("5")
            await idle(app, pilot)
            table = app.screen.query_one("#shots", DataTable)
            assert table.row_count == len(shots) - 1
            assert any(n.severity == "warning" and f"shot {victim.id} ({victim.original_name}" in n.message
                       for n in app._notifications)
