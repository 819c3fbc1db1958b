"""Live sketch of a session's target setup (thesis Appendix C): release point O at the origin, the
reference marker R, and each target at R + c, seen from above and from the side."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from rich.style import Style
from rich.text import Text
from textual.widget import Widget

from puckapp.tui.components.canvas import Canvas, View

ORIGIN = Style(color="bright_white", bold=True)
REF = Style(color="magenta", bold=True)
TARGET = Style(color="green", bold=True)
ICE = Style(color="bright_blue")
AXIS = Style(color="grey62")


@dataclass(frozen=True)
class SketchTarget:
    name: str
    offset: tuple[float, float, float]  # c, m
    diameter_m: float


class TargetSketch(Widget):
    """Top view (x across, y up the page toward the targets) and side view (y across, z up)."""

    DEFAULT_CSS = """
    TargetSketch { height: 12; min-width: 30; }
    """

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self.targets: tuple[SketchTarget, ...] = ()
        self.reference_m: tuple[float, float, float] | None = None

    def show(self, targets: Sequence[SketchTarget], reference_m: tuple[float, float, float] | None = None) -> None:
        self.targets = tuple(targets)
        self.reference_m = reference_m
        self.refresh()

    def _points(self) -> tuple[tuple[float, float, float], list[tuple[str, tuple[float, float, float], float]]]:
        ref = self.reference_m or (0.0, 0.0, 0.0)
        pts = [(t.name, tuple(r + c for r, c in zip(ref, t.offset)), t.diameter_m) for t in self.targets]
        return ref, pts  # type: ignore[return-value]

    def render(self) -> Text:
        cols, rows = self.size.width, self.size.height - 1
        if cols < 20 or rows < 4:
            return Text("")
        ref, pts = self._points()
        half = (cols - 1) // 2
        left = self._top(half, rows, ref, pts)
        right = self._side(cols - half - 1, rows, ref, pts)
        lines = []
        for a, b in zip(left.split("\n"), right.split("\n")):
            lines.append(Text.assemble(a, Text("│", AXIS), b))
        note = ("R where a capture saw it" if self.reference_m is not None
                else "R at O (no sample)" if cols < 110 else "R drawn at O until a sample capture gives its position")
        lines.append(Text.assemble(("O", ORIGIN), " release  ", ("R", REF), " reference  ",
                                   ("●", TARGET), " target = R + c   ", (note, AXIS), no_wrap=True,
                                   overflow="ellipsis"))
        return Text("\n").join(lines)

    def _top(self, cols, rows, ref, pts) -> Text:
        xs = [0.0, ref[0]] + [p[1][0] for p in pts]
        ys = [0.0, ref[1]] + [p[1][1] for p in pts]
        # screen x = global x (right), screen up = global y (toward the targets)
        view = View.fit(min(xs) - 0.5, max(xs) + 0.5, min(ys) - 0.3, max(ys) + 0.3, cols, rows, equal=True)
        c = Canvas(cols, rows, view)
        for name, p, dia in pts:
            c.line(p[0] - dia / 2, p[1], p[0] + dia / 2, p[1], TARGET)
            c.line(ref[0], ref[1], p[0], p[1], AXIS)
        for name, p, _ in pts:
            c.text(p[0], p[1], "●", TARGET)
            c.text(p[0] + 0.0, p[1], " " + name, TARGET)
        c.text(ref[0], ref[1], "R", REF)
        c.text(0.0, 0.0, "O", ORIGIN)
        c.text_at(0, 0, "top", AXIS)
        return c.to_text()

    def _side(self, cols, rows, ref, pts) -> Text:
        ys = [0.0, ref[1]] + [p[1][1] for p in pts]
        zs = [0.0, ref[2]] + [p[1][2] for p in pts]
        view = View.fit(min(ys) - 0.3, max(ys) + 0.5, min(zs + [0.0]) - 0.1, max(zs) + 0.3, cols, rows,
                        equal=False)
        c = Canvas(cols, rows, view)
        c.line(view.x0, 0.0, view.x1, 0.0, ICE)
        for name, p, dia in pts:
            c.line(p[1], p[2] - dia / 2, p[1], p[2] + dia / 2, TARGET)
        for name, p, dia in pts:
            c.text(p[1], p[2], "●", TARGET)
            c.text(p[1], p[2] + dia, name, TARGET, align="centre")
        c.text(ref[1], ref[2], "R", REF)
        c.text(0.0, 0.0, "O", ORIGIN)
        c.text_at(0, 0, "side", AXIS)
        return c.to_text()
