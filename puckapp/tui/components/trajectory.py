"""Side (y-z) and top (y-x) views of a flown shot, drawn with braille dots."""

from __future__ import annotations

import numpy as np
from rich.style import Style
from rich.text import Text
from textual.widget import Widget

from puckapp.tui.components.canvas import Canvas, View

PATH = Style(color="yellow")
ICE = Style(color="bright_blue")
TARGET = Style(color="green", bold=True)
AXIS = Style(color="grey62")


class TrajectoryView(Widget):
    """Two stacked plots of a trajectory: side view (height over distance) and top view."""

    DEFAULT_CSS = """
    TrajectoryView { height: 1fr; min-height: 10; }
    """

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self.position: np.ndarray | None = None  # (N, 3) m
        self.target_m: tuple[float, float, float] | None = None
        self.radius_m = 0.1635
        self.message = "no trajectory"

    def show(self, position: np.ndarray | None, target_m=None, radius_m: float | None = None,
             message: str = "") -> None:
        self.position = None if position is None else np.asarray(position, float)
        self.target_m = None if target_m is None else tuple(map(float, target_m))
        if radius_m:
            self.radius_m = float(radius_m)
        self.message = message or ("no trajectory" if position is None else "")
        self.refresh()

    def _plot(self, cols: int, rows: int, horiz: np.ndarray, vert: np.ndarray, t_h: float | None,
              t_v: float | None, label: str, ice: bool) -> list[Text]:
        lo_v = min(float(vert.min()), 0.0 if ice else float(vert.min()))
        hi_v = float(vert.max())
        if t_v is not None:
            lo_v, hi_v = min(lo_v, t_v - self.radius_m), max(hi_v, t_v + self.radius_m)
        if hi_v - lo_v < 0.5:
            mid = (hi_v + lo_v) / 2
            lo_v, hi_v = mid - 0.25, mid + 0.25
            if ice:
                lo_v = min(lo_v, 0.0)
        x1 = max(float(horiz.max()), t_h or 0.0)
        view = View.fit(min(0.0, float(horiz.min())), x1, lo_v, hi_v, cols, rows, equal=False)
        c = Canvas(cols, rows, view)
        if ice:
            c.line(view.x0, 0.0, view.x1, 0.0, ICE)
        if t_h is not None and t_v is not None:
            c.line(t_h, t_v - self.radius_m, t_h, t_v + self.radius_m, TARGET)
        c.polyline(horiz, vert, PATH)
        c.text_at(0, 0, label, AXIS)
        c.text_at(cols - 1, rows - 1, f"{x1:.1f} m", AXIS, align="right")
        c.text_at(cols - 1, 0, f"{hi_v * 100:+.0f} cm", AXIS, align="right")
        if rows > 3:
            c.text_at(0, rows - 1, f"{lo_v * 100:+.0f} cm", AXIS)
        return [c.to_text()]

    def render(self) -> Text:
        cols, rows = self.size.width, self.size.height
        if self.position is None or len(self.position) < 2 or cols < 10 or rows < 4:
            return Text(self.message, style=AXIS)
        p = self.position
        top_rows = rows // 2
        side_rows = rows - top_rows
        t = self.target_m
        side = self._plot(cols, side_rows, p[:, 1], p[:, 2], t[1] if t else None, t[2] if t else None,
                          "side: height z over distance y", ice=True)
        top = self._plot(cols, top_rows, p[:, 1], p[:, 0], t[1] if t else None, t[0] if t else None,
                         "top: sideways x over distance y", ice=False)
        return Text("\n").join(side + top)
