"""The terminal drawings (canvas, target face, sketch). Watch mode's core: tests/store/test_watch.py."""

from __future__ import annotations

import pytest

from puckapp.tui.components.canvas import BRAILLE_BASE, Canvas, View


def test_canvas_line_circle_and_text():
    c = Canvas(10, 5, View(0, 10, 0, 10))
    c.line(0, 5, 10, 5)
    row = c.lines()[2]  # y = 5 is the middle row of five
    assert all(BRAILLE_BASE < ord(ch) <= BRAILLE_BASE + 0xFF for ch in row)
    c2 = Canvas(20, 10, View.fit(-1, 1, -1, 1, 20, 10, equal=True))
    c2.circle(0, 0, 0.9)
    c2.text(0, 0, "X")
    lines = c2.lines()
    assert lines[5][10] == "X" or lines[4][10] == "X"
    filled = sum(ch != " " for line in lines for ch in line)
    assert 20 < filled < 150  # a ring, not a filled disc or nothing


def test_equal_view_keeps_aspect():
    v = View.fit(0, 183, 0, 122, 80, 20, equal=True, margin=0)
    # dots are square: data units per dot the same on both axes
    assert (v.x1 - v.x0) / (2 * 80) == pytest.approx((v.y1 - v.y0) / (4 * 20))
    assert v.x0 <= 0 and v.x1 >= 183 and v.y0 <= 0 and v.y1 >= 122


def test_file_names_are_cut_in_the_middle_keeping_take_number_and_extension():
    from puckapp.tui.core import middle_truncate

    name = "Session_2026-12-15_AlexTremblay_wrist_near_take_0012.c3d"
    for width in (12, 16, 24, 40):
        cut = middle_truncate(name, width)
        assert len(cut) == width and "…" in cut and cut.endswith("0012.c3d"), cut
    assert middle_truncate("short.csv", 20) == "short.csv"


def test_tables_give_the_room_left_to_the_columns_in_rank_order():
    from puckapp.tui.components.fit_table import Col, share

    cols = [Col("id", "id", 4), Col("player", "player", 8, flex=1, want=24), Col("file", "file", 8, flex=2),
            Col("reason", "reason", 6, flex=3)]
    # 80 cells: the player's name is given its full length first, then the file name
    w = share(cols, 80, longest={"player": 13, "file": 40, "reason": 90})
    assert w["player"] == 13 and w["id"] == 4 and w["file"] > 8
    # wide: everyone gets their longest content, the reason takes the rest
    w = share(cols, 200, longest={"player": 13, "file": 40, "reason": 90})
    assert (w["player"], w["file"]) == (13, 40) and w["reason"] == 90


async def test_the_import_tree_cuts_long_names_in_the_middle(seeded, tmp_path):
    from rich.style import Style

    from tests.tui.conftest import idle, make_app, until

    folder = tmp_path / "exports"
    folder.mkdir()
    (folder / "Session_2026-12-15_AlexTremblay_wrist_near_take_0012.c3d").write_bytes(b"x")
    app = make_app(seeded, tmp_path, start_dir=folder)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("3")
        await idle(app, pilot)
        tree = app.screen.query_one("#tree")
        await until(pilot, lambda: len(tree.root.children) == 1)
        node = tree.root.children[0]
        label = tree.render_label(node, Style(), Style()).plain
        assert "…" in label and label.rstrip().endswith("0012.c3d"), label
