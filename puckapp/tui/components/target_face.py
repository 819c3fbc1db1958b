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
SIGMA = Style(color="magenta", bold=True)
MEASURED = Style(color="bright_white", bold=True)


@dataclass(frozen=True)
class Sigma:
    """A 1 sigma ellipse of an impact (cm): centre, sigma x, sigma z and their correlation."""

    x_cm: float
    z_cm: float
    sx_cm: float
    sz_cm: float
    corr: float = 0.0

    def points(self, k: float = 1.0) -> list[tuple[float, float]]:
        from puckapp.analysis.spread import ellipse_xy

        return ellipse_xy(self.x_cm, self.z_cm, self.sx_cm, self.sz_cm, self.corr, k, n=96)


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
        self.sigma: Sigma | None = None  # the highlighted shot's 1 sigma ellipse
        self.measured: tuple[float, float] | None = None  # its measured position M, cm
        self.zoom = False  # True: the window closes in on the highlighted shot and its ellipse

    def show(self, marks: list[Mark] | tuple[Mark, ...], *, diameter_m: float | None = None,
             height_m: float | None = None, highlight: int | None = None, caption: str = "",
             sigma: Sigma | None = None, measured: tuple[float, float] | None = None) -> None:
        self.marks = tuple(marks)
        if diameter_m:
            self.diameter_m = float(diameter_m)
        if height_m:
            self.height_m = float(height_m)
        self.highlight = highlight
        self.caption = caption
        self.sigma = sigma
        self.measured = measured
        self.refresh()

    def toggle_zoom(self) -> bool:
        """Zoom in on the highlighted shot's ellipse (or back out); False if there is none to zoom on."""
        if self.sigma is None and not self.zoom:
            return False
        self.zoom = not self.zoom
        self.refresh()
        return True

    def _zoom_window(self) -> tuple[float, float, float, float]:
        """A window around the highlighted impact holding its 2 sigma ellipse and M, at least 2 cm wide."""
        sg = self.sigma
        assert sg is not None
        pts = sg.points(2.0) + ([self.measured] if self.measured else [])
        half = max(1.0, *(max(abs(x - sg.x_cm), abs(z - sg.z_cm)) for x, z in pts)) * 1.15
        return sg.x_cm - half, sg.x_cm + half, sg.z_cm - half, sg.z_cm + half

    def render(self) -> Text:
        cols, rows = self.size.width, self.size.height - 1
        if cols < 4 or rows < 2:
            return Text("")
        h = 100.0 * self.height_m
        r = 50.0 * self.diameter_m
        nx0, nx1, nz0, nz1 = -NET_WIDTH_CM / 2, NET_WIDTH_CM / 2, -h, NET_HEIGHT_CM - h
        zoomed = self.zoom and self.sigma is not None
        if zoomed:
            view = View.fit(*self._zoom_window(), cols, rows, equal=True, margin=0.0)
        else:
            xs = [max(-MAX_EXTENT_CM, min(MAX_EXTENT_CM, m.x_cm)) for m in self.marks]
            zs = [max(-h, min(MAX_EXTENT_CM, m.z_cm)) for m in self.marks]
            view = View.fit(min([nx0, *xs]), max([nx1, *xs]), min([nz0, *zs]), max([nz1, *zs]),
                            cols, rows, equal=True)
        c = Canvas(cols, rows, view)
        c.line(view.x0, -h, view.x1, -h, ICE)  # the ice
        c.rect(nx0, nz0, nx1, nz1, NET)
        c.circle(0.0, 0.0, r, TARGET)
        if view.x0 <= 0.0 <= view.x1 and view.y0 <= 0.0 <= view.y1:
            c.text(0.0, 0.0, "·", CENTRE)
        if not zoomed:
            c.text(nx0, nz1, "net", NET)
        if self.sigma is not None:
            pts = self.sigma.points()
            c.polyline([x for x, _ in pts], [z for _, z in pts], SIGMA)
        if self.measured is not None:
            c.text(self.measured[0], self.measured[1], "o", MEASURED)
        ordered = sorted(self.marks, key=lambda m: m.shot_id == self.highlight)
        for m in ordered:
            inside = view.x0 <= m.x_cm <= view.x1 and view.y0 <= m.z_cm <= view.y1
            if zoomed and not inside:
                continue  # zoomed in: the other shots are off this window, not piled on its edge
            x = max(view.x0, min(view.x1, m.x_cm))
            z = max(view.y0, min(view.y1, m.z_cm))
            is_new = self.highlight is not None and m.shot_id == self.highlight
            glyph = "+" if m.kind == "slap" else "x"
            c.text(x, z, glyph.upper() if is_new and glyph == "x" else glyph, NEW if is_new else OLD)
        out = c.to_text()
        legend = Text(no_wrap=True, overflow="ellipsis")
        if zoomed:
            sg = self.sigma
            legend.append(f"zoom {view.x1 - view.x0:.1f} cm wide", SELECTED)
            legend.append(f"  ◯ 1σ ±{sg.sx_cm:.2f}×{sg.sz_cm:.2f} cm", SIGMA)
            if self.measured is not None:
                legend.append("  o measured", MEASURED)
            legend.append("  z: whole net", NET)
            return Text("\n").join([out, legend])
        legend.append(f"net {NET_WIDTH_CM:.0f}×{NET_HEIGHT_CM:.0f} cm", NET)
        legend.append("  ○ ⌀{:.1f} cm".format(2 * r), TARGET)
        legend.append("  x wrist  + slap", OLD)
        if self.measured is not None:
            legend.append("  o measured", MEASURED)
        if self.sigma is not None:
            sg = self.sigma
            legend.append(f"  ◯ 1σ ±{sg.sx_cm:.2f}×{sg.sz_cm:.2f} cm (z zooms)", SIGMA)
        if self.caption:
            legend.append("  " + self.caption, SELECTED)
        return Text("\n").join([out, legend])
