"""A small braille-dot canvas for drawing in the terminal (2x4 dots per cell, square dots).

Plain drawing (no textual import): data coordinates map to dots; lines, circles, rectangles and
text labels go on; `to_text()` gives a Rich Text with one style per cell (last drawn wins).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rich.style import Style
from rich.text import Text

_BITS = ((0x01, 0x08), (0x02, 0x10), (0x04, 0x20), (0x40, 0x80))  # [row][col] of a 2x4 cell
BRAILLE_BASE = 0x2800


@dataclass(frozen=True)
class View:
    """Data window: x in [x0, x1], y in [y0, y1] (y up)."""

    x0: float
    x1: float
    y0: float
    y1: float

    @staticmethod
    def fit(x0: float, x1: float, y0: float, y1: float, cols: int, rows: int, *, equal: bool,
            margin: float = 0.04) -> "View":
        """A window holding the box, padded; with equal=True one data unit is as long on both axes
        (braille dots are square, so the picture is not stretched)."""
        w = max(x1 - x0, 1e-9)
        h = max(y1 - y0, 1e-9)
        x0, x1 = x0 - margin * w, x1 + margin * w
        y0, y1 = y0 - margin * h, y1 + margin * h
        if equal:
            dots_w, dots_h = 2 * max(cols, 1), 4 * max(rows, 1)
            scale = min(dots_w / (x1 - x0), dots_h / (y1 - y0))
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            hw, hh = dots_w / scale / 2, dots_h / scale / 2
            return View(cx - hw, cx + hw, cy - hh, cy + hh)
        return View(x0, x1, y0, y1)


class Canvas:
    """cols x rows terminal cells of braille dots over a data View."""

    def __init__(self, cols: int, rows: int, view: View) -> None:
        self.cols, self.rows = max(int(cols), 1), max(int(rows), 1)
        self.view = view
        self._dots = [[0] * self.cols for _ in range(self.rows)]
        self._style: list[list[Style | None]] = [[None] * self.cols for _ in range(self.rows)]
        self._chars: list[list[tuple[str, Style | None] | None]] = [[None] * self.cols for _ in range(self.rows)]

    # -- coordinates
    def to_dot(self, x: float, y: float) -> tuple[float, float]:
        v = self.view
        px = (x - v.x0) / (v.x1 - v.x0) * (2 * self.cols)
        py = (v.y1 - y) / (v.y1 - v.y0) * (4 * self.rows)
        return px, py

    def to_cell(self, x: float, y: float) -> tuple[int, int]:
        px, py = self.to_dot(x, y)
        return int(math.floor(px / 2)), int(math.floor(py / 4))

    def _set(self, px: int, py: int, style: Style | None) -> None:
        if 0 <= px < 2 * self.cols and 0 <= py < 4 * self.rows:
            c, r = px // 2, py // 4
            self._dots[r][c] |= _BITS[py % 4][px % 2]
            if style is not None:
                self._style[r][c] = style

    # -- drawing in data coordinates
    def point(self, x: float, y: float, style: Style | None = None) -> None:
        px, py = self.to_dot(x, y)
        self._set(int(math.floor(px)), int(math.floor(py)), style)

    def line(self, x0: float, y0: float, x1: float, y1: float, style: Style | None = None) -> None:
        a, b = self.to_dot(x0, y0), self.to_dot(x1, y1)
        n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
        for i in range(n + 1):
            t = i / n
            self._set(int(math.floor(a[0] + t * (b[0] - a[0]))), int(math.floor(a[1] + t * (b[1] - a[1]))), style)

    def polyline(self, xs, ys, style: Style | None = None) -> None:
        pts = [(float(x), float(y)) for x, y in zip(xs, ys)]
        for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
            self.line(x0, y0, x1, y1, style)
        if len(pts) == 1:
            self.point(*pts[0], style)

    def rect(self, x0: float, y0: float, x1: float, y1: float, style: Style | None = None) -> None:
        self.polyline([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], style)

    def circle(self, cx: float, cy: float, r: float, style: Style | None = None) -> None:
        px_per_unit = 2 * self.cols / (self.view.x1 - self.view.x0)
        n = max(16, int(2 * math.pi * r * px_per_unit * 1.5))
        ang = [2 * math.pi * i / n for i in range(n + 1)]
        self.polyline([cx + r * math.cos(a) for a in ang], [cy + r * math.sin(a) for a in ang], style)

    def text(self, x: float, y: float, label: str, style: Style | None = None, *, align: str = "left") -> None:
        """Characters over the cells starting at data point (x, y) (align left/centre/right)."""
        c, r = self.to_cell(x, y)
        self.text_at(c, r, label, style, align=align)

    def text_at(self, col: int, row: int, label: str, style: Style | None = None, *, align: str = "left") -> None:
        if align == "centre":
            col -= len(label) // 2
        elif align == "right":
            col -= len(label) - 1
        if not 0 <= row < self.rows:
            return
        for i, ch in enumerate(label):
            if 0 <= col + i < self.cols:
                self._chars[row][col + i] = (ch, style)

    # -- output
    def to_text(self, base: Style | None = None) -> Text:
        out = Text(no_wrap=True, overflow="crop")
        for r in range(self.rows):
            for c in range(self.cols):
                over = self._chars[r][c]
                if over is not None:
                    out.append(over[0], over[1] or base)
                else:
                    bits = self._dots[r][c]
                    out.append(chr(BRAILLE_BASE + bits) if bits else " ", self._style[r][c] or base)
            if r < self.rows - 1:
                out.append("\n")
        return out

    def lines(self) -> list[str]:
        """The plain characters, row by row (for tests)."""
        return self.to_text().plain.split("\n")
