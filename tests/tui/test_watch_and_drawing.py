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
