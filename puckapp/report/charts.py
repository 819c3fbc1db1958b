"""Report charts drawn with ReportLab graphics: target faces, session trends, Bland-Altman plots.

Target faces on one page share one window and one cm-per-point scale (`face_layout`), so a target
looks the same size on every face. Points are semi-transparent, and beyond DENSITY_FROM shots on a
face a density shading carries the picture with the target outline drawn over it. Each shot type
has its own colour and marker, and its mean point of impact a large hollow marker of the same shape,
so two means that coincide stay apart. The grouping circle is solid inside the net, dashed outside
it, and never drawn below the ice or outside the chart. Axis ticks come in 1-2-5 steps with the
decimals the step needs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from reportlab.graphics.shapes import (
    Circle, Drawing, Group, Line, Path, PolyLine, Polygon, Rect, String,
)
from reportlab.lib import colors
from reportlab.pdfgen.canvas import FILL_NON_ZERO

from puckapp.analysis.accuracy import (
    NET_HEIGHT_M, NET_WIDTH_M, SHOT_TYPE_ORDER, ShotPoint, TrendPoint, order_names, quadrant_counts,
    shot_types_of,
)
from puckapp.analysis.geometry import minimum_enclosing_circle
from puckapp.analysis.validation import BlandAltman
from puckapp.report.model import TargetSpec
from puckapp.report.text import (
    FONT, FONT_BOLD, clean, fmt, nice_date, register_fonts, runs, text_width,
)

INK = colors.HexColor("#222222")
MUTED = colors.HexColor("#666666")
GRID = colors.HexColor("#e3e3e3")
AXIS = colors.HexColor("#8a8a8a")
NET = colors.HexColor("#333333")
TARGET_FILL = colors.HexColor("#ffd966")
TARGET_EDGE = colors.HexColor("#b8860b")
ICE = colors.HexColor("#7fb3d5")
ICE_FILL = colors.HexColor("#eef5fb")
DENSITY = colors.HexColor("#34495e")
DENSITY_FROM = 100          # shots on one face beyond which the face is shaded by density

# Shot-type styles: colour and marker, distinguishable in greyscale print too.
TYPE_STYLE: dict[str, tuple[colors.Color, str]] = {
    "wrist": (colors.HexColor("#1f5fbf"), "circle"),
    "slap": (colors.HexColor("#c0392b"), "triangle"),
}
EXTRA_STYLES: tuple[tuple[colors.Color, str], ...] = (
    (colors.HexColor("#2e8b57"), "square"),
    (colors.HexColor("#8e44ad"), "diamond"),
    (colors.HexColor("#d35400"), "circle"),
)


def type_style(shot_type: str, order: Sequence[str] = SHOT_TYPE_ORDER) -> tuple[colors.Color, str]:
    if shot_type in TYPE_STYLE:
        return TYPE_STYLE[shot_type]
    extras = [s for s in order if s not in TYPE_STYLE]
    i = extras.index(shot_type) if shot_type in extras else 0
    return EXTRA_STYLES[i % len(EXTRA_STYLES)]


def _shape_points(kind: str, x: float, y: float, h: float) -> list[float] | None:
    if kind == "triangle":
        r = h * 1.25
        return [x, y + r, x - r * 0.866, y - r * 0.5, x + r * 0.866, y - r * 0.5]
    if kind == "diamond":
        r = h * 1.2
        return [x, y + r, x + r, y, x, y - r, x - r, y]
    if kind == "square":
        r = h * 0.9
        return [x - r, y - r, x + r, y - r, x + r, y + r, x - r, y + r]
    return None


_OCTAGON = [(math.cos(math.pi * (k + 0.5) / 4), math.sin(math.pi * (k + 0.5) / 4)) for k in range(8)]


def dot(x: float, y: float, r: float, **style):
    """A small filled circle: an octagon below 3.5 pt radius (looks the same, draws far faster)."""
    if r >= 3.5:
        return Circle(x, y, r, **style)
    return Polygon([v for cx, cy in _OCTAGON for v in (x + r * cx, y + r * cy)], **style)


def marker(kind: str, x: float, y: float, size: float, fill: colors.Color | None, *,
           stroke: colors.Color | None = colors.white, stroke_width: float = 0.4,
           opacity: float = 1.0):
    """A marker shape of the given kind centred on (x, y); size is its width in points."""
    h = size / 2.0
    style = dict(strokeColor=stroke, strokeWidth=stroke_width, fillColor=fill)
    if fill is not None and opacity < 1.0:
        style["fillOpacity"] = opacity
    pts = _shape_points(kind, x, y, h)
    return dot(x, y, h, **style) if pts is None else Polygon(pts, **style)


def markers_path(kind: str, xy: Sequence[tuple[float, float]], size: float, fill: colors.Color | None,
                 *, stroke: colors.Color | None = None, stroke_width: float = 0.4,
                 opacity: float = 1.0) -> Path:
    """Many markers of one style as one path: one drawing operation instead of one per marker
    (used from DENSITY_FROM shots on, where overlaps need no alpha build-up of their own)."""
    h = size / 2.0
    path = Path(fillColor=fill, strokeColor=stroke, strokeWidth=stroke_width,
                fillMode=FILL_NON_ZERO)
    if fill is not None and opacity < 1.0:
        path.fillOpacity = opacity
    for x, y in xy:
        pts = _shape_points(kind, x, y, h) or [v for cx, cy in _OCTAGON for v in (x + h * cx, y + h * cy)]
        path.moveTo(pts[0], pts[1])
        for i in range(2, len(pts), 2):
            path.lineTo(pts[i], pts[i + 1])
        path.closePath()
    return path


def segments_path(lines: Sequence[tuple[float, float, float, float]], color: colors.Color,
                  width: float, dash: list[float] | None = None) -> Path:
    """Many line segments of one style as one path."""
    path = Path(fillColor=None, strokeColor=color, strokeWidth=width, strokeDashArray=dash)
    for x0, y0, x1, y1 in lines:
        path.moveTo(x0, y0)
        path.lineTo(x1, y1)
    return path


def mean_marker(kind: str, x: float, y: float, col: colors.Color, size: float = 11.0) -> Group:
    """The mean point of impact: a large hollow marker of the type's shape on a white halo."""
    g = Group()
    g.add(marker(kind, x, y, size, None, stroke=colors.white, stroke_width=4.0))
    g.add(marker(kind, x, y, size, None, stroke=col, stroke_width=2.0))
    g.add(Circle(x, y, 1.6, fillColor=col, strokeColor=None))
    return g


# ----------------------------------------------------------------------------- axes and ticks

def nice_step(span: float, target_ticks: int = 6) -> float:
    """A 1, 2 or 5 x 10^k step giving about target_ticks intervals over span."""
    if not math.isfinite(span) or span <= 0:
        return 1.0
    raw = span / max(target_ticks, 1)
    k = math.floor(math.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10.0 ** k >= raw * (1 - 1e-9):
            return m * 10.0 ** k
    return 10.0 ** (k + 1)


def tick_decimals(step: float) -> int:
    """Decimals that show every multiple of step exactly (0.2 -> 1, 0.05 -> 2, 5 -> 0)."""
    for d in range(0, 7):
        if abs(round(step, d) - step) <= 1e-9 * max(step, 1e-12):
            return d
    return 6


def ticks(lo: float, hi: float, target_ticks: int = 6, step: float | None = None) -> list[float]:
    """Multiples of a nice step inside [lo, hi]."""
    step = step or nice_step(hi - lo, target_ticks)
    first = math.ceil(lo / step - 1e-9)
    last = math.floor(hi / step + 1e-9)
    d = tick_decimals(step)
    return [round(k * step, d) + 0.0 for k in range(first, last + 1)]


def fmt_tick(v: float, step: float) -> str:
    return fmt(v, tick_decimals(step))


@dataclass(frozen=True)
class Axes:
    """A rectangular plot area mapping data (x0..x1, y0..y1) to drawing points."""

    left: float
    bottom: float
    width: float
    height: float
    x0: float
    x1: float
    y0: float
    y1: float

    def px(self, x: float) -> float:
        return self.left + (x - self.x0) / (self.x1 - self.x0) * self.width

    def py(self, y: float) -> float:
        return self.bottom + (y - self.y0) / (self.y1 - self.y0) * self.height

    @property
    def top(self) -> float:
        return self.bottom + self.height

    @property
    def right(self) -> float:
        return self.left + self.width

    def draw_frame(self, d: Drawing, xlabel: str, ylabel: str, *, xticks: bool = True,
                   font_size: float = 7.5, x_target: int = 7, y_target: int = 5,
                   step: float | None = None) -> None:
        """Grid, frame, numeric tick labels and axis titles (step: the same step on both axes)."""
        xstep = step or nice_step(self.x1 - self.x0, x_target)
        ystep = step or nice_step(self.y1 - self.y0, y_target)
        xs = ticks(self.x0, self.x1, step=xstep) if xticks else []
        ys = ticks(self.y0, self.y1, step=ystep)
        for x in xs:
            d.add(Line(self.px(x), self.bottom, self.px(x), self.top, strokeColor=GRID,
                       strokeWidth=0.5))
            d.add(String(self.px(x), self.bottom - font_size - 2.5, fmt_tick(x, xstep),
                         fontName=FONT, fontSize=font_size, fillColor=INK, textAnchor="middle"))
        for y in ys:
            d.add(Line(self.left, self.py(y), self.right, self.py(y), strokeColor=GRID,
                       strokeWidth=0.5))
            d.add(String(self.left - 3, self.py(y) - font_size * 0.35, fmt_tick(y, ystep),
                         fontName=FONT, fontSize=font_size, fillColor=INK, textAnchor="end"))
        d.add(Rect(self.left, self.bottom, self.width, self.height, fillColor=None,
                   strokeColor=AXIS, strokeWidth=0.7))
        if xlabel:
            d.add(String(self.left + self.width / 2, self.bottom - 2 * font_size - 6, xlabel,
                         fontName=FONT, fontSize=font_size + 0.5, fillColor=INK,
                         textAnchor="middle"))
        if ylabel:
            widest = max((text_width(fmt_tick(y, ystep), font_size) for y in ys), default=10)
            g = Group(String(0, 0, ylabel, fontName=FONT, fontSize=font_size + 0.5, fillColor=INK,
                             textAnchor="middle"))
            g.translate(self.left - widest - 6 - font_size * 0.4, self.bottom + self.height / 2)
            g.rotate(90)
            d.add(g)


def text_runs(x: float, y: float, text: str, size: float, font: str = FONT,
              color: colors.Color = INK) -> Group:
    """A drawing string in its font runs, so that CJK characters use the CJK font."""
    g = Group()
    for name, run in runs(clean(text), font):
        g.add(String(x, y, run, fontName=name, fontSize=size, fillColor=color))
        x += text_width(run, size, name)
    return g


Swatch = Callable[[Drawing, float, float], None]


def legend(items: Sequence[tuple[Swatch, str]], width: float, font_size: float = 7.5) -> Drawing:
    """A legend Drawing laying out (swatch, text) items in rows that fit width."""
    rows: list[list[tuple[Swatch, str, float]]] = [[]]
    used = 0.0
    for sw, text in items:
        w = 20 + text_width(text, font_size) + 12
        if rows[-1] and used + w > width:
            rows.append([])
            used = 0.0
        rows[-1].append((sw, text, used))
        used += w
    line_h = font_size + 6
    d = Drawing(width, line_h * len(rows) + 2)
    for r, row in enumerate(rows):
        y = d.height - (r + 1) * line_h + 4
        for sw, text, x in row:
            sw(d, x + 8, y + font_size * 0.35)
            d.add(String(x + 20, y, text, fontName=FONT, fontSize=font_size, fillColor=INK))
    return d


# ----------------------------------------------------------------------------- target faces

def _circles(points: Sequence[ShotPoint]) -> dict[str, tuple[float, float, float]]:
    """Grouping circle (cx, cz, r in cm) of each shot type with at least two shots."""
    return dict(_circles_of(tuple(points)))


@lru_cache(maxsize=64)
def _circles_of(points: tuple[ShotPoint, ...]) -> tuple[tuple[str, tuple[float, float, float]], ...]:
    out = {}
    for st in shot_types_of(points):
        sel = [(100 * p.x_m, 100 * p.z_m) for p in points if p.shot_type == st]
        if len(sel) >= 2:
            c = minimum_enclosing_circle(sel)
            if c.r > 0:
                out[st] = (c.cx, c.cy, c.r)
    return tuple(out.items())


def _net_cm(target: TargetSpec) -> tuple[float, float, float, float]:
    h = 100.0 * target.height_m
    x0 = 100.0 * (target.net_offset_x_m - NET_WIDTH_M / 2)
    return x0, x0 + 100.0 * NET_WIDTH_M, -h, 100.0 * NET_HEIGHT_M - h


@dataclass(frozen=True)
class FaceLayout:
    """One window (cm around the target centre) and one scale (points per cm) for a page's faces."""

    x0: float
    x1: float
    z0: float
    z1: float
    scale: float
    left: float = 40.0
    bottom: float = 30.0
    top: float = 4.0

    @property
    def plot_w(self) -> float:
        return (self.x1 - self.x0) * self.scale

    @property
    def plot_h(self) -> float:
        return (self.z1 - self.z0) * self.scale

    @property
    def width(self) -> float:
        return self.plot_w + self.left + 6.0

    @property
    def height(self) -> float:
        return self.plot_h + self.bottom + self.top


def face_layout(points: Sequence[ShotPoint], targets: Sequence[TargetSpec], cell_width: float,
                max_height: float, *, measured: bool = False) -> FaceLayout:
    """The shared window and scale so that every face fits cell_width x max_height points."""
    ext_x: list[float] = []
    ext_z: list[float] = []
    for t in targets:
        nx0, nx1, nz0, nz1 = _net_cm(t)
        r = 50.0 * t.diameter_m
        ext_x += [nx0, nx1, -r, r]
        ext_z += [nz0 - 8.0, nz1 + 12.0, -r, r]
        pts = [p for p in points if p.target == t.name and (p.has_measurement or not measured)]
        ext_x += [100 * p.x_m for p in pts]
        ext_z += [100 * p.z_m for p in pts]
        if measured:
            ext_x += [100 * p.measured_x_m for p in pts]
            ext_z += [100 * p.measured_z_m for p in pts]
        # Grouping circles do not widen the window: they are clipped to it (a wide circle would
        # otherwise shrink every face on the page).
    pad = 8.0
    x0, x1 = min(ext_x) - pad, max(ext_x) + pad
    z0, z1 = min(ext_z) - pad, max(ext_z) + pad
    probe = FaceLayout(x0, x1, z0, z1, 1.0)
    avail_w = cell_width - probe.left - 6.0
    avail_h = max_height - probe.bottom - probe.top
    scale = max(min(avail_w / (x1 - x0), avail_h / (z1 - z0)), 1e-3)
    # Widen the window on the axis with room to spare, so the face fills its cell at that scale.
    extra_x = avail_w / scale - (x1 - x0)
    return FaceLayout(x0 - extra_x / 2, x1 + extra_x / 2, z0, z1, scale)


def _segments(flags: list[int | None], pts: list[tuple[float, float]]
              ) -> list[tuple[int, list[float]]]:
    """Runs of consecutive points with the same flag (None: not drawn) as (flag, polyline)."""
    out: list[tuple[int, list[float]]] = []
    prev = None
    for f, (x, y) in zip(flags, pts):
        if f is None:
            prev = None
            continue
        if prev is None or f != prev:
            start = out[-1][1][-2:] if out and prev is not None else []
            out.append((f, start + [x, y]))
        else:
            out[-1][1].extend([x, y])
        prev = f
    return [(f, line) for f, line in out if len(line) >= 4]


EDGE = colors.HexColor("#e67e00")     # the ring around a shot "on the edge"


def shot_face(points: Sequence[ShotPoint], target: TargetSpec, layout: FaceLayout, *,
              measured: bool = False, ylabel: bool = True, edge_cm: dict | None = None,
              link_scale: float = 1.0) -> Drawing:
    """One target face: shots as the shooter sees them (x right, z up, cm), at the layout's scale.

    measured=True draws thesis Fig. 6 instead: each shot's model estimate E joined by a dotted line
    to its measured position M (open circle), for the shots that have a measurement.
    edge_cm: the position error (cm) per (shot type, target): a shot that close to the target's edge
    gets an orange ring ("on the edge"). Each shot type's 1 sigma (solid) and 2 sigma (dotted)
    dispersion ellipse is drawn in its colour. link_scale (measured only): E is drawn at
    M + link_scale (E - M), so that links of a centimetre show at whole-net scale.
    """
    register_fonts()
    pts = [p for p in points if p.target == target.name and (p.has_measurement or not measured)]
    lay = layout
    d = Drawing(lay.width, lay.height)
    ax = Axes(lay.left, lay.bottom, lay.plot_w, lay.plot_h, lay.x0, lay.x1, lay.z0, lay.z1)
    step = nice_step(max(lay.x1 - lay.x0, lay.z1 - lay.z0), 8)
    ax.draw_frame(d, "left (\u2212) / right (+) of centre, cm",
                  "below (\u2212) / above (+), cm" if ylabel else "", step=step)
    nx0, nx1, nz0, nz1 = _net_cm(target)
    r_cm = 50.0 * target.diameter_m

    if ax.y0 < nz0 < ax.y1:   # the ice: nothing below it is physical
        d.add(Rect(ax.left, ax.bottom, ax.width, ax.py(nz0) - ax.bottom, fillColor=ICE_FILL,
                   strokeColor=None))
        d.add(Line(ax.left, ax.py(nz0), ax.right, ax.py(nz0), strokeColor=ICE, strokeWidth=2))
        d.add(String(ax.left + 3, ax.py(nz0) - 8.5, "ice", fontName=FONT, fontSize=6.5,
                     fillColor=colors.HexColor("#2e6f9e")))
    d.add(Rect(ax.px(nx0), ax.py(nz0), (nx1 - nx0) * lay.scale, (nz1 - nz0) * lay.scale,
               fillColor=None, strokeColor=NET, strokeWidth=1.3, strokeDashArray=[5, 2.5]))
    d.add(Line(ax.px(0), ax.bottom, ax.px(0), ax.top, strokeColor=AXIS, strokeWidth=0.5))
    d.add(Line(ax.left, ax.py(0), ax.right, ax.py(0), strokeColor=AXIS, strokeWidth=0.5))
    d.add(Circle(ax.px(0), ax.py(0), r_cm * lay.scale, fillColor=TARGET_FILL,
                 strokeColor=TARGET_EDGE, strokeWidth=1.0))

    dense = len(pts) > DENSITY_FROM and not measured
    if dense:
        _density(d, ax, pts, lay.scale)
    order = shot_types_of(pts)
    many = len(pts) > DENSITY_FROM
    msize = 3.2 if dense else 5.5
    opacity = 0.45 if dense else 0.75
    def at(p: ShotPoint) -> tuple[float, float]:
        """Where a shot's E is drawn (magnified from M on the measured face)."""
        if not measured:
            return 100 * p.x_m, 100 * p.z_m
        return (100 * (p.measured_x_m + link_scale * (p.x_m - p.measured_x_m)),
                100 * (p.measured_z_m + link_scale * (p.z_m - p.measured_z_m)))

    if measured:   # E joined to M by a dotted line, M an open circle
        e = [(ax.px(at(p)[0]), ax.py(at(p)[1])) for p in pts]
        m = [(ax.px(100 * p.measured_x_m), ax.py(100 * p.measured_z_m)) for p in pts]
        d.add(segments_path([(a[0], a[1], b[0], b[1]) for a, b in zip(e, m)], INK,
                            0.6 if link_scale == 1 else 0.9, [1.2, 1.6]))
        if many:
            d.add(markers_path("circle", m, 5.2, colors.white, stroke=INK, stroke_width=0.8))
        else:
            for mx, my in m:
                d.add(dot(mx, my, 2.6, fillColor=colors.white, strokeColor=INK, strokeWidth=0.8))
    for st in order:
        col, kind = type_style(st, order)
        xy = [(ax.px(at(p)[0]), ax.py(at(p)[1])) for p in pts if p.shot_type == st]
        if many:
            d.add(markers_path(kind, xy, msize, col, stroke=None if dense else colors.white,
                               stroke_width=0.3, opacity=opacity))
            continue
        for x, y in xy:
            d.add(marker(kind, x, y, msize, col, stroke=colors.white, stroke_width=0.3,
                         opacity=opacity))
    # The target's edge on top of the shots, so it stays visible under any number of them.
    d.add(Circle(ax.px(0), ax.py(0), r_cm * lay.scale, fillColor=None, strokeColor=TARGET_EDGE,
                 strokeWidth=1.2))
    if not measured and edge_cm:
        from puckapp.analysis.validation import on_the_edge

        ring = [(ax.px(100 * p.x_m), ax.py(100 * p.z_m)) for p in pts
                if (p.shot_type, p.target) in edge_cm and on_the_edge(p, edge_cm[(p.shot_type, p.target)])]
        for x, y in ring:
            d.add(Circle(x, y, msize * 0.9, fillColor=None, strokeColor=EDGE, strokeWidth=1.1))
    if not measured:
        from puckapp.analysis.spread import shot_type_ellipses

        for st, e in shot_type_ellipses(pts, target.name).items():
            col, _ = type_style(st, order)
            for k, dash in ((1.0, None), (2.0, [1.2, 1.8])):
                _clipped_line(d, ax, e.outline(k, 64), col, dash)
        for st, (cx, cz, cr) in _circles(pts).items():
            col, _ = type_style(st, order)
            _grouping_circle(d, ax, (cx, cz, cr), (nx0, nx1, nz0, nz1), col)
        for st in order:
            col, kind = type_style(st, order)
            sel = [p for p in pts if p.shot_type == st]
            d.add(mean_marker(kind, ax.px(100 * sum(p.x_m for p in sel) / len(sel)),
                              ax.py(100 * sum(p.z_m for p in sel) / len(sel)), col))
        _quadrant_labels(d, ax, pts, (nx0, nx1, nz0, nz1))
    if not pts:
        d.add(String(ax.left + ax.width / 2, ax.bottom + ax.height * 0.72,
                     "no measured shots" if measured else "no shots at this target",
                     fontName=FONT_BOLD, fontSize=9, fillColor=INK, textAnchor="middle"))
    return d


def _density(d: Drawing, ax: Axes, pts: Sequence[ShotPoint], scale: float, levels: int = 8) -> None:
    """Shade square cells (about 7 points wide) by how many shots fell in them, in a few levels
    (one path per level)."""
    cell = max(2.0, round(7.0 / scale))
    xs = np.array([100 * p.x_m for p in pts])
    zs = np.array([100 * p.z_m for p in pts])
    ix = np.floor(xs / cell).astype(int)
    iz = np.floor(zs / cell).astype(int)
    cells, counts = np.unique(np.stack([ix, iz], axis=1), axis=0, return_counts=True)
    top = float(counts.max())
    paths: dict[int, Path] = {}
    w = cell * scale
    for (cx, cz), c in zip(cells, counts):
        x0, z0 = cx * cell, cz * cell
        if x0 < ax.x0 or x0 + cell > ax.x1 or z0 < ax.y0 or z0 + cell > ax.y1:
            continue   # cells cut by the frame are left out rather than drawn over it
        level = min(levels - 1, int(math.sqrt(c / top) * levels))
        if level not in paths:
            paths[level] = Path(fillColor=DENSITY, strokeColor=None, fillMode=FILL_NON_ZERO,
                                fillOpacity=0.12 + 0.6 * (level + 1) / levels)
        px, py = ax.px(x0), ax.py(z0)
        path = paths[level]
        path.moveTo(px, py)
        path.lineTo(px + w, py)
        path.lineTo(px + w, py + w)
        path.lineTo(px, py + w)
        path.closePath()
    for level in sorted(paths):
        d.add(paths[level])


def _grouping_circle(d: Drawing, ax: Axes, circle: tuple[float, float, float],
                     net: tuple[float, float, float, float], col: colors.Color) -> None:
    """The circle solid inside the net, dashed outside it, not drawn below the ice or off the chart."""
    cx, cz, r = circle
    nx0, nx1, nz0, nz1 = net
    pts, flags = [], []
    for a in np.linspace(0.0, 2 * math.pi, 241):
        x, z = cx + r * math.cos(a), cz + r * math.sin(a)
        pts.append((ax.px(x), ax.py(z)))
        if z < nz0 or not (ax.x0 <= x <= ax.x1 and ax.y0 <= z <= ax.y1):
            flags.append(None)
        else:
            flags.append(1 if (nx0 <= x <= nx1 and z <= nz1) else 2)
    for flag, line in _segments(flags, pts):
        d.add(PolyLine(line, strokeColor=col, strokeWidth=0.7, strokeOpacity=0.55,
                       strokeDashArray=None if flag == 1 else [3, 2.2]))


def _clipped_line(d: Drawing, ax: Axes, outline: Sequence[tuple[float, float]], col: colors.Color,
                  dash: list[float] | None) -> None:
    """A closed outline (cm) drawn where it lies inside the chart."""
    pts = [(ax.px(x), ax.py(z)) for x, z in outline]
    flags = [1 if (ax.x0 <= x <= ax.x1 and ax.y0 <= z <= ax.y1) else None for x, z in outline]
    for _, line in _segments(flags, pts):
        d.add(PolyLine(line, strokeColor=col, strokeWidth=1.1, strokeDashArray=dash))


def _label(d: Drawing, x: float, y: float, text: str, anchor: str, fs: float = 6.5) -> None:
    """Small grey text on a white backing, so that it stays legible over shots and circles."""
    w = text_width(text, fs)
    x0 = x if anchor == "start" else (x - w if anchor == "end" else x - w / 2)
    d.add(Rect(x0 - 1.2, y - 1.6, w + 2.4, fs + 1.6, fillColor=colors.white, fillOpacity=0.8,
               strokeColor=None))
    d.add(String(x, y, text, fontName=FONT, fontSize=fs, fillColor=MUTED, textAnchor=anchor))


def _quadrant_labels(d: Drawing, ax: Axes, pts: Sequence[ShotPoint],
                     net: tuple[float, float, float, float]) -> None:
    """Counts of the misses per quadrant in the net's corners, and of the misses outside the net."""
    if not pts:
        return
    nx0, nx1, nz0, nz1 = net
    q = quadrant_counts(pts)
    fs = 6.5
    spots = (("top left", "top_left", nx0, nz1, "start", -1),
             ("top right", "top_right", nx1, nz1, "end", -1),
             ("bottom left", "bottom_left", nx0, nz0, "start", 1),
             ("bottom right", "bottom_right", nx1, nz0, "end", 1))
    for label, key, x, z, anchor, up in spots:
        px = ax.px(x) + (3 if anchor == "start" else -3)
        py = ax.py(z) + (3 if up > 0 else -fs - 2)
        _label(d, px, py, f"{label} {q[key]}", anchor, fs)
    _label(d, min(ax.px(nx1), ax.right - 2), min(ax.py(nz1) + 3, ax.top - fs - 1),
           f"missed the net {q['missed_net']}", "end", fs)


def face_legend(points: Sequence[ShotPoint], targets: Sequence[TargetSpec], width: float, *,
                measured: bool = False, edge_cm: dict | None = None) -> Drawing:
    """The legend of a page's faces: exactly what they draw, in the colours they draw it."""
    pts = [p for p in points if any(p.target == t.name for t in targets)
           and (p.has_measurement or not measured)]
    order = shot_types_of(pts)
    items: list[tuple[Swatch, str]] = []
    circles = {st for t in targets for st in _circles([p for p in pts if p.target == t.name])}
    from puckapp.analysis.spread import shot_type_ellipses

    ellipses = {st for t in targets for st in shot_type_ellipses(pts, t.name)}
    dense = not measured and any(sum(p.target == t.name for p in pts) > DENSITY_FROM for t in targets)
    for st in order:
        col, kind = type_style(st, order)
        name = st.capitalize()
        items.append((lambda dd, x, y, k=kind, c=col: dd.add(marker(k, x, y, 6, c, opacity=0.75)),
                      f"{name} shot" if not measured else f"{name}: model estimate E"))
        if not measured:
            items.append((lambda dd, x, y, k=kind, c=col: dd.add(mean_marker(k, x, y, c, 10)),
                          f"{name} mean"))
            if st in circles:
                items.append((lambda dd, x, y, c=col: [
                    dd.add(Line(x - 8, y, x - 1, y, strokeColor=c, strokeWidth=0.9)),
                    dd.add(Line(x + 1, y, x + 8, y, strokeColor=c, strokeWidth=0.9,
                                strokeDashArray=[3, 2.2]))], f"{name} grouping circle"))
            if st in ellipses:
                items.append((lambda dd, x, y, c=col: [
                    dd.add(Line(x - 8, y, x - 1, y, strokeColor=c, strokeWidth=1.1)),
                    dd.add(Line(x + 1, y, x + 8, y, strokeColor=c, strokeWidth=1.1,
                                strokeDashArray=[1.2, 1.8]))], f"{name} 1\u03c3 / 2\u03c3 ellipse"))
    if not measured and edge_cm:
        from puckapp.analysis.validation import on_the_edge

        if any((p.shot_type, p.target) in edge_cm and on_the_edge(p, edge_cm[(p.shot_type, p.target)])
               for p in pts):
            items.append((lambda dd, x, y: dd.add(Circle(x, y, 4.5, fillColor=None, strokeColor=EDGE,
                                                         strokeWidth=1.1)), "On the edge"))
    if measured:
        items.append((lambda dd, x, y: dd.add(Circle(x, y, 2.6, fillColor=colors.white,
                                                     strokeColor=INK, strokeWidth=0.8)),
                      "Measured M (dotted line to E)"))
    if dense:
        items.append((lambda dd, x, y: dd.add(Rect(x - 6, y - 4, 12, 8, fillColor=DENSITY,
                                                   fillOpacity=0.5, strokeColor=None)),
                      "Shading: more shots"))
    dia = sorted({fmt(100 * t.diameter_m, 0) for t in targets})
    items.append((lambda dd, x, y: dd.add(Circle(x, y, 4.5, fillColor=TARGET_FILL,
                                                 strokeColor=TARGET_EDGE)),
                  f"Target \u00d8 {' / '.join(dia)} cm"))
    items.append((lambda dd, x, y: dd.add(Line(x - 8, y, x + 8, y, strokeColor=NET, strokeWidth=1.3,
                                               strokeDashArray=[4, 2])),
                  f"Net opening {fmt(100 * NET_WIDTH_M, 0)} \u00d7 {fmt(100 * NET_HEIGHT_M, 0)} cm"))
    items.append((lambda dd, x, y: dd.add(Line(x - 8, y, x + 8, y, strokeColor=ICE, strokeWidth=2)),
                  "Ice"))
    return legend(items, width)


# ----------------------------------------------------------------------------- trends

def trend_chart(trend: Sequence[TrendPoint], metric: str, ylabel: str, width: float, height: float,
                *, current: frozenset[str] = frozenset(), small_n: int = 10) -> Drawing:
    """A player's sessions (oldest left): the value with its 95 % interval and n on every point.

    metric "on_target" (percent, Wilson interval) or "radial" (cm, t interval); sessions in
    `current` are the report's own (bold label, larger marker), those with n < small_n hollow.
    """
    register_fonts()
    d = Drawing(width, height)
    if metric == "on_target":
        vals = [(t.on_target_pct, t.on_target_lo, t.on_target_hi) for t in trend]
    else:
        vals = [(t.mean_radial_cm, max(t.mean_radial_lo, 0.0) if math.isfinite(t.mean_radial_lo)
                 else math.nan, t.mean_radial_hi) for t in trend]
    finite = [v for trip in vals for v in trip if math.isfinite(v)]
    lo = 0.0
    hi = max(finite, default=1.0)
    if metric == "on_target":
        hi = min(max(hi, 10.0), 100.0)
    hi = hi * 1.12 + 1e-9
    if metric == "on_target":
        hi = min(hi, 108.0)
    left, right, bottom, top = 38.0, 8.0, 28.0, 14.0
    n = len(trend)
    ax = Axes(left, bottom, width - left - right, height - bottom - top, -0.5, n - 0.5, lo, hi)
    ax.draw_frame(d, "", "", xticks=False, y_target=4,
                  step=nice_step(min(hi, 100.0) if metric == "on_target" else hi, 4))
    d.add(String(left, height - 9, ylabel, fontName=FONT_BOLD, fontSize=8, fillColor=INK))
    col = colors.HexColor("#1f5fbf")
    line = [c for i, (v, _, _) in enumerate(vals) if math.isfinite(v) for c in (ax.px(i), ax.py(v))]
    if len(line) >= 4:
        d.add(PolyLine(line, strokeColor=col, strokeWidth=1.2))
    every = max(1, math.ceil(n / 8))
    for i, (t, (v, vlo, vhi)) in enumerate(zip(trend, vals)):
        x = ax.px(i)
        mine = t.date in current
        if math.isfinite(vlo) and math.isfinite(vhi):
            y0, y1 = ax.py(vlo), ax.py(min(vhi, ax.y1))
            d.add(Line(x, y0, x, y1, strokeColor=col, strokeWidth=0.9))
            d.add(Line(x - 3, y0, x + 3, y0, strokeColor=col, strokeWidth=0.9))
            if vhi <= ax.y1:
                d.add(Line(x - 3, y1, x + 3, y1, strokeColor=col, strokeWidth=0.9))
        if math.isfinite(v):
            small = t.n < small_n
            d.add(Circle(x, ax.py(v), 4.2 if mine else 3.0,
                         fillColor=colors.white if small else col, strokeColor=col,
                         strokeWidth=1.3 if mine else 0.9))
            label_y = min(ax.py(vhi) if math.isfinite(vhi) else ax.py(v), ax.top - 8) + 3
            d.add(String(x + 5, max(label_y, ax.py(v) + 5), f"n = {t.n}", fontName=FONT,
                         fontSize=6.5, fillColor=MUTED))
        if i % every == 0 or i == n - 1 or mine:
            d.add(String(x, ax.bottom - 9, nice_date(t.date), fontName=FONT_BOLD if mine else FONT,
                         fontSize=6.8, fillColor=INK, textAnchor="middle"))
            if mine:
                d.add(String(x, ax.bottom - 17, "this report", fontName=FONT, fontSize=6,
                             fillColor=MUTED, textAnchor="middle"))
    return d


# ----------------------------------------------------------------------------- Bland-Altman

def bland_altman_chart(ba: BlandAltman, title: str, width: float, height: float) -> Drawing:
    """D against M (cm) with the bias line, the bias +/- 1.96 SD limits and the regression line."""
    register_fonts()
    d = Drawing(width, height)
    m = [100 * v for v in ba.measured_m]
    dd = [100 * v for v in ba.difference_m]
    lines = [100 * v for v in (ba.bias_m, ba.loa_lower_m, ba.loa_upper_m) if math.isfinite(v)]
    ys = dd + lines
    y_lo, y_hi = (min(ys), max(ys)) if ys else (-1.0, 1.0)
    x_lo, x_hi = (min(m), max(m)) if m else (-1.0, 1.0)
    ypad = 0.12 * (y_hi - y_lo or 2.0)
    xpad = 0.06 * (x_hi - x_lo or 2.0)
    left, right, bottom, top = 46.0, 58.0, 36.0, 20.0
    ax = Axes(left, bottom, width - left - right, height - bottom - top,
              x_lo - xpad, x_hi + xpad, y_lo - ypad, y_hi + ypad)
    axis = ba.axis.lower()
    ax.draw_frame(d, f"Measured position M{axis} (cm)", f"Error D{axis} = E \u2212 M (cm)",
                  x_target=5, y_target=6)
    d.add(text_runs(left, height - 13, f"{title} (n = {ba.n})", 9, FONT_BOLD))
    if math.isfinite(ba.bias_m):
        specs = [(ba.bias_m, "bias", colors.HexColor("#1f5fbf"), None, 1.4)]
        if math.isfinite(ba.sd_m):
            specs += [(ba.loa_upper_m, "+1.96 SD", colors.HexColor("#c0392b"), [5, 3], 1.1),
                      (ba.loa_lower_m, "\u22121.96 SD", colors.HexColor("#c0392b"), [5, 3], 1.1)]
        for v, name, col, dash, lw in specs:
            y = ax.py(100 * v)
            d.add(Line(ax.left, y, ax.right, y, strokeColor=col, strokeWidth=lw,
                       strokeDashArray=dash))
            d.add(String(ax.right + 3, y + 1, name, fontName=FONT, fontSize=7, fillColor=col))
            d.add(String(ax.right + 3, y - 7.5, f"{fmt(100 * v, 2)} cm", fontName=FONT,
                         fontSize=7, fillColor=col))
    if math.isfinite(ba.slope) and m:
        mbar = sum(m) / len(m)
        xa, xb = ax.x0, ax.x1
        ya = 100 * ba.intercept_m + ba.slope * (xa - mbar)
        yb = 100 * ba.intercept_m + ba.slope * (xb - mbar)
        if ax.y0 <= ya <= ax.y1 and ax.y0 <= yb <= ax.y1:
            d.add(Line(ax.px(xa), ax.py(ya), ax.px(xb), ax.py(yb),
                       strokeColor=colors.HexColor("#2e8b57"), strokeWidth=1.0,
                       strokeDashArray=[1.5, 2]))
    grey = colors.HexColor("#555555")
    hands = list(ba.hands) if len(ba.hands) == len(m) else [""] * len(m)
    both = {"L", "R"} <= set(hands)
    for hand in ("", "L", "R"):
        sel = [(x, y) for x, y, h in zip(m, dd, hands) if (h if both else "") == hand]
        if not sel:
            continue
        col, kind = HAND_STYLE.get(hand, (grey, "circle")) if both else (grey, "circle")
        d.add(markers_path(kind, [(ax.px(x), ax.py(y)) for x, y in sel], 4.4, col, opacity=0.7))
        if both and hand:
            mean = sum(y for _, y in sel) / len(sel)
            if ax.y0 <= mean <= ax.y1:
                d.add(Line(ax.left, ax.py(mean), ax.left + 0.25 * ax.width, ax.py(mean), strokeColor=col,
                           strokeWidth=1.0))
                d.add(String(ax.left + 0.25 * ax.width + 2, ax.py(mean) - 2.5,
                             f"{hand} {fmt(mean, 2)}", fontName=FONT, fontSize=6.5, fillColor=col))
    return d


# Left- and right-handed shooters in the validation charts: colour and shape.
HAND_STYLE = {"L": (colors.HexColor("#7d3c98"), "circle"), "R": (colors.HexColor("#138d75"), "square")}


# ----------------------------------------------------------------------------- model error vs sigma

def error_ellipse_chart(ne, width: float, height: float) -> Drawing:
    """Each validation shot's model error D = E - M (x across, z up, cm, one scale on both axes)
    with its own 1 sigma ellipse around it: where the ellipses cover the origin, the model error is
    within what the capture's noise explains. `ne` is analysis.spread.NormalisedErrors."""
    from puckapp.analysis.spread import ellipse_xy

    register_fonts()
    d = Drawing(width, height)
    left, bottom, top, right = 46.0, 34.0, 6.0, 8.0
    reach = [abs(v) + 1.2 * s for v, s in zip(ne.d_x_cm, ne.sigma_x_cm)] + \
            [abs(v) + 1.2 * s for v, s in zip(ne.d_z_cm, ne.sigma_z_cm)]
    half = max(reach, default=1.0) * 1.08 or 1.0
    w, h = width - left - right, height - bottom - top
    scale = min(w, h) / (2 * half)
    hx, hz = w / scale / 2, h / scale / 2
    ax = Axes(left, bottom, w, h, -hx, hx, -hz, hz)
    ax.draw_frame(d, "error D left (\u2212) / right (+), cm", "error D low (\u2212) / high (+), cm",
                  step=nice_step(2 * min(hx, hz), 6))
    d.add(Line(ax.px(0), ax.bottom, ax.px(0), ax.top, strokeColor=AXIS, strokeWidth=0.6))
    d.add(Line(ax.left, ax.py(0), ax.right, ax.py(0), strokeColor=AXIS, strokeWidth=0.6))
    order = order_names(ne.shot_types, SHOT_TYPE_ORDER)
    for st in order:
        col, kind = type_style(st, order)
        for dx, dz, sx, sz, c, t in zip(ne.d_x_cm, ne.d_z_cm, ne.sigma_x_cm, ne.sigma_z_cm, ne.corr,
                                        ne.shot_types):
            if t != st:
                continue
            ring = ellipse_xy(dx, dz, sx, sz, c)
            d.add(Polygon([v for x, z in ring for v in (ax.px(x), ax.py(z))], fillColor=col,
                          fillOpacity=0.10, strokeColor=col, strokeWidth=0.6))
            d.add(marker(kind, ax.px(dx), ax.py(dz), 4.2, col, stroke=colors.white, stroke_width=0.3))
    return d


def error_ellipse_legend(ne, width: float) -> Drawing:
    order = order_names(ne.shot_types, SHOT_TYPE_ORDER)
    items: list[tuple[Swatch, str]] = []
    for st in order:
        col, kind = type_style(st, order)
        items.append((lambda dd, x, y, k=kind, c=col: dd.add(marker(k, x, y, 6, c)),
                      f"{st.capitalize()}: model error D of one shot"))
    items.append((lambda dd, x, y: dd.add(Circle(x, y, 5, fillColor=INK, fillOpacity=0.1,
                                                 strokeColor=INK, strokeWidth=0.6)),
                  "its 1\u03c3 ellipse (the capture's noise)"))
    return legend(items, width)


# ----------------------------------------------------------------------------- speed and accuracy

def speed_chart(points: Sequence[ShotPoint], width: float, height: float) -> Drawing:
    """Distance from the centre against launch speed, each shot type in its colour and shape, with
    each type's least-squares line."""
    register_fonts()
    d = Drawing(width, height)
    sel = [p for p in points if math.isfinite(p.speed_mps)]
    if not sel:
        return d
    v = [p.speed_mps for p in sel]
    r = [100.0 * p.radial_m for p in sel]
    pad = max(1.0, 0.06 * (max(v) - min(v)))
    left, right, bottom, top = 36.0, 8.0, 30.0, 6.0
    ax = Axes(left, bottom, width - left - right, height - bottom - top, min(v) - pad, max(v) + pad,
              0.0, max(r) * 1.08 + 1.0)
    ax.draw_frame(d, "launch speed, m/s", "distance from centre, cm", x_target=5, y_target=4)
    order = shot_types_of(sel)
    for st in order:
        col, kind = type_style(st, order)
        g = [p for p in sel if p.shot_type == st]
        d.add(markers_path(kind, [(ax.px(p.speed_mps), ax.py(100.0 * p.radial_m)) for p in g], 4.5, col,
                           stroke=colors.white, stroke_width=0.3, opacity=0.75))
        gv = np.array([p.speed_mps for p in g])
        if len(g) >= 3 and np.ptp(gv) > 0:
            slope, icpt = np.polyfit(gv, [100.0 * p.radial_m for p in g], 1)
            a, b = float(gv.min()), float(gv.max())
            d.add(Line(ax.px(a), ax.py(max(ax.y0, min(ax.y1, icpt + slope * a))), ax.px(b),
                       ax.py(max(ax.y0, min(ax.y1, icpt + slope * b))), strokeColor=col, strokeWidth=1.0,
                       strokeDashArray=[3, 2]))
    return d
