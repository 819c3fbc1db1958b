"""The target face as the shooter sees it (thesis Fig. 9): virtual net, target circle, shot marks."""

from __future__ import annotations

from dataclasses import dataclass

from rich.style import Style
from rich.text import Text
from textual.widget import Widget

from puckapp.tui.components.canvas import Canvas, View

NET_WIDTH_CM = 183.0
NET_HEIGHT_CM = 122.0
MAX_EXTENT_CM = 400.0  # shots further out are clipped to the frame edge (marked with an arrow)

NET = Style(color="grey70")
ICE = Style(color="bright_blue")
TARGET = Style(color="green", bold=True)
CENTRE = Style(color="green")
OLD = Style(color="cyan")
NEW = Style(color="black", bgcolor="yellow", bold=True)
SELECTED = Style(color="yellow", bold=True)


@dataclass(frozen=True)
class Mark:
    """One shot's impact relative to the target centre (cm, x right, z up)."""

    x_cm: float
    z_cm: float
    shot_id: int | None = None
    kind: str = ""  # shot type: "wrist" marks "w"... shown as x for wrist, + for slap


class TargetFace(Widget):
    """Draws marks on the target face; `newest` is highlighted (the real-time feedback view)."""

    DEFAULT_CSS = """
    TargetFace { height: 1fr; min-height: 8; min-width: 24; }
    """

    def __init__(self, *, name: str | None = None, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(name=name, id=id, classes=classes)
        self.marks: tuple[Mark, ...] = ()
        self.highlight: int | None = None
        self.diameter_m = 0.327
        self.height_m = 0.76
        self.caption = ""

    def show(self, marks: list[Mark] | tuple[Mark, ...], *, diameter_m: float | None = None,
             height_m: float | None = None, highlight: int | None = None, caption: str = "") -> None:
        self.marks = tuple(marks)
        if diameter_m:
            self.diameter_m = float(diameter_m)
        if height_m:
            self.height_m = float(height_m)
        self.highlight = highlight
        self.caption = caption
        self.refresh()

    def render(self) -> Text:
        cols, rows = self.size.width, self.size.height - 1
        if cols < 4 or rows < 2:
            return Text("")
        h = 100.0 * self.height_m
        r = 50.0 * self.diameter_m
        nx0, nx1, nz0, nz1 = -NET_WIDTH_CM / 2, NET_WIDTH_CM / 2, -h, NET_HEIGHT_CM - h
        xs = [max(-MAX_EXTENT_CM, min(MAX_EXTENT_CM, m.x_cm)) for m in self.marks]
        zs = [max(-h, min(MAX_EXTENT_CM, m.z_cm)) for m in self.marks]
        view = View.fit(min([nx0, *xs]), max([nx1, *xs]), min([nz0, *zs]), max([nz1, *zs]),
                        cols, rows, equal=True)
        c = Canvas(cols, rows, view)
        c.line(view.x0, -h, view.x1, -h, ICE)  # the ice
        c.rect(nx0, nz0, nx1, nz1, NET)
        c.circle(0.0, 0.0, r, TARGET)
        c.text(0.0, 0.0, "·", CENTRE)
        c.text(nx0, nz1, "net", NET)
        ordered = sorted(self.marks, key=lambda m: m.shot_id == self.highlight)
        for m in ordered:
            x = max(view.x0, min(view.x1, m.x_cm))
            z = max(view.y0, min(view.y1, m.z_cm))
            is_new = self.highlight is not None and m.shot_id == self.highlight
            glyph = "+" if m.kind == "slap" else "x"
            c.text(x, z, glyph.upper() if is_new and glyph == "x" else glyph, NEW if is_new else OLD)
        out = c.to_text()
        legend = Text(no_wrap=True, overflow="ellipsis")
        legend.append(f"net {NET_WIDTH_CM:.0f}×{NET_HEIGHT_CM:.0f} cm", NET)
        legend.append("  ○ ⌀{:.1f} cm".format(2 * r), TARGET)
        legend.append("  x wrist  + slap", OLD)
        if self.caption:
            legend.append("  " + self.caption, SELECTED)
        return Text("\n").join([out, legend])
