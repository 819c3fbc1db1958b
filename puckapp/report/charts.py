"""Report charts drawn with ReportLab graphics (Drawing + shapes): shot chart, trends, Bland-Altman."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from reportlab.graphics.shapes import Circle, Drawing, Group, Line, PolyLine, Polygon, Rect, String
from reportlab.lib import colors
from reportlab.pdfbase.pdfmetrics import stringWidth

from puckapp.analysis.accuracy import (
    SHOT_TYPE_ORDER, TARGET_ORDER, SessionAccuracy, ShotPoint, order_names, shot_types_of,
)
from puckapp.analysis.geometry import minimum_enclosing_circle
from puckapp.analysis.validation import BlandAltman
from puckapp.report.model import NET_HEIGHT_M, NET_WIDTH_M, TargetSpec

FONT = "Helvetica"
FONT_BOLD = "Helvetica-Bold"
INK = colors.HexColor("#222222")
GRID = colors.HexColor("#dddddd")
AXIS = colors.HexColor("#888888")
TARGET_FILL = colors.HexColor("#ffd966")
ICE = colors.HexColor("#7fb3d5")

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
TARGET_DASH: tuple[tuple[int, ...] | None, ...] = (None, (5, 3), (1, 2), (8, 2, 2, 2))


def type_style(shot_type: str, order: Sequence[str]) -> tuple[colors.Color, str]:
    if shot_type in TYPE_STYLE:
        return TYPE_STYLE[shot_type]
    extras = [s for s in order if s not in TYPE_STYLE]
    return EXTRA_STYLES[extras.index(shot_type) % len(EXTRA_STYLES)] if shot_type in extras \
        else EXTRA_STYLES[0]


def marker(kind: str, x: float, y: float, size: float, fill: colors.Color) -> Group:
    """A filled marker of the given kind centred on (x, y); size is its width in points."""
    h = size / 2.0
    g = Group()
    stroke = dict(strokeColor=colors.white, strokeWidth=0.4, fillColor=fill)
    if kind == "circle":
        g.add(Circle(x, y, h, **stroke))
    elif kind == "triangle":
        r = h * 1.2
        g.add(Polygon([x, y + r, x - r * 0.866, y - r * 0.5, x + r * 0.866, y - r * 0.5], **stroke))
    elif kind == "square":
        g.add(Rect(x - h * 0.9, y - h * 0.9, h * 1.8, h * 1.8, **stroke))
    else:  # diamond
        r = h * 1.2
        g.add(Polygon([x, y + r, x + r, y, x, y - r, x - r, y], **stroke))
    return g


def nice_step(span: float, target_ticks: int = 6) -> float:
    """A 1/2/2.5/5 x 10^k tick step giving about target_ticks ticks over span."""
    if not math.isfinite(span) or span <= 0:
        return 1.0
    raw = span / max(target_ticks, 1)
    k = math.floor(math.log10(raw))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if m * 10**k >= raw:
            return m * 10**k
    return 10.0 ** (k + 1)


def ticks(lo: float, hi: float, target_ticks: int = 6) -> list[float]:
    step = nice_step(hi - lo, target_ticks)
    first = math.ceil(lo / step - 1e-9) * step
    out, v = [], first
    while v <= hi + 1e-9 * step:
        out.append(0.0 if abs(v) < 1e-9 * step else v)
        v += step
    return out


def fmt_tick(v: float, step: float) -> str:
    decimals = 0 if step >= 1 else min(3, int(math.ceil(-math.log10(step) - 1e-9)))
    return f"{v:.{decimals}f}"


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

    def draw_frame(self, d: Drawing, xlabel: str, ylabel: str, *, xticks: bool = True,
                   font_size: float = 8.0, tick_target: int = 7, equal: bool = False) -> None:
        """Grid, frame, numeric tick labels and axis titles (equal: same tick step on y as x)."""
        xs = ticks(self.x0, self.x1, tick_target) if xticks else []
        xstep = nice_step(self.x1 - self.x0, tick_target)
        if equal:
            ystep = xstep
            first = math.ceil(self.y0 / ystep - 1e-9)
            ys = [0.0 if k == 0 else k * ystep for k in range(first, int(math.floor(
                self.y1 / ystep + 1e-9)) + 1)]
        else:
            ys = ticks(self.y0, self.y1, max(4, int(tick_target * self.height / max(self.width, 1))))
            ystep = ys[1] - ys[0] if len(ys) > 1 else 1.0
        for x in xs:
            d.add(Line(self.px(x), self.bottom, self.px(x), self.bottom + self.height,
                       strokeColor=GRID, strokeWidth=0.5))
            d.add(String(self.px(x), self.bottom - font_size - 3, fmt_tick(x, xstep),
                         fontName=FONT, fontSize=font_size, fillColor=INK, textAnchor="middle"))
        for y in ys:
            d.add(Line(self.left, self.py(y), self.left + self.width, self.py(y),
                       strokeColor=GRID, strokeWidth=0.5))
            d.add(String(self.left - 4, self.py(y) - font_size * 0.35, fmt_tick(y, ystep),
                         fontName=FONT, fontSize=font_size, fillColor=INK, textAnchor="end"))
        d.add(Rect(self.left, self.bottom, self.width, self.height, fillColor=None,
                   strokeColor=AXIS, strokeWidth=0.8))
        d.add(String(self.left + self.width / 2, self.bottom - 2 * font_size - 8, xlabel,
                     fontName=FONT, fontSize=font_size + 1, fillColor=INK, textAnchor="middle"))
        label = String(0, 0, ylabel, fontName=FONT, fontSize=font_size + 1, fillColor=INK,
                       textAnchor="middle")
        widest = max((stringWidth(fmt_tick(y, ystep), FONT, font_size) for y in ys), default=10)
        g = Group(label)
        g.translate(self.left - widest - 10 - font_size, self.bottom + self.height / 2)
        g.rotate(90)
        d.add(g)


def _legend(d: Drawing, items: list[tuple[object, str]], x: float, y: float, max_width: float,
            font_size: float = 8.5) -> float:
    """Lay out (swatch-callable, text) items in rows from (x, y) downwards; returns the last row y."""
    cx, cy = x, y
    for draw_swatch, text in items:
        w = 18 + stringWidth(text, FONT, font_size) + 14
        if cx + w > x + max_width and cx > x:
            cx, cy = x, cy - font_size - 6
        draw_swatch(d, cx + 7, cy + font_size * 0.35)
        d.add(String(cx + 17, cy, text, fontName=FONT, fontSize=font_size, fillColor=INK))
        cx += w
    return cy


def _circle_pts(cx: float, cy: float, r: float, n: int = 90) -> list[float]:
    pts: list[float] = []
    for i in range(n + 1):
        a = 2 * math.pi * i / n
        pts += [cx + r * math.cos(a), cy + r * math.sin(a)]
    return pts


def shot_chart(points: Sequence[ShotPoint], target: TargetSpec, width: float,
               max_height: float, *, measured: bool = False) -> Drawing:
    """Shots on the target face (x right, z up, cm, equal scale) with target disc and virtual net.

    measured=True draws thesis Fig. 6 instead: each shot's model estimate E joined by a dotted
    line to its measured position M (open circle), for the shots that have a measurement.
    """
    pts = [p for p in points if p.target == target.name and (p.has_measurement or not measured)]
    r_cm = 50.0 * target.diameter_m
    h_cm = 100.0 * target.height_m
    net_x0 = 100.0 * (target.net_offset_x_m - NET_WIDTH_M / 2)
    net_x1 = 100.0 * (target.net_offset_x_m + NET_WIDTH_M / 2)
    net_z0, net_z1 = -h_cm, 100.0 * NET_HEIGHT_M - h_cm
    xs = [100.0 * p.x_m for p in pts]
    zs = [100.0 * p.z_m for p in pts]
    # Data extent: net, target, shots and each shot type's grouping circle, plus a margin.
    circles = {}
    for st in shot_types_of(pts):
        sel = [(100 * p.x_m, 100 * p.z_m) for p in pts if p.shot_type == st]
        if len(sel) >= 2:
            circles[st] = minimum_enclosing_circle(sel)
    ext_x = [net_x0, net_x1, -r_cm, r_cm] + xs
    ext_z = [net_z0 - 6.0, net_z1, -r_cm, r_cm] + zs
    if measured:
        ext_x += [100.0 * p.measured_x_m for p in pts]
        ext_z += [100.0 * p.measured_z_m for p in pts]
        circles = {}
    for c in circles.values():
        ext_x += [c.cx - c.r, c.cx + c.r]
        ext_z += [c.cy - c.r, c.cy + c.r]
    pad = 10.0
    dx0, dx1 = min(ext_x) - pad, max(ext_x) + pad
    dz0, dz1 = min(ext_z) - pad, max(ext_z) + pad

    left, right, bottom, legend_h = 52.0, 12.0, 40.0, 44.0
    top = 8.0
    plot_w = width - left - right
    plot_h_max = max_height - bottom - legend_h - top
    scale = min(plot_w / (dx1 - dx0), plot_h_max / (dz1 - dz0))   # points per cm, equal axes
    # Widen the data range on the axis with room to spare, keeping the scale equal.
    cxm, czm = (dx0 + dx1) / 2, (dz0 + dz1) / 2
    half_x, half_z = plot_w / scale / 2, (dz1 - dz0) / 2
    plot_h = (dz1 - dz0) * scale
    height = plot_h + bottom + legend_h + top
    ax = Axes(left, bottom + legend_h, plot_w, plot_h, cxm - half_x, cxm + half_x,
              czm - half_z, czm + half_z)
    d = Drawing(width, height)
    ax.draw_frame(d, "Left (-) / right (+) of target centre, x (cm)",
                  "Below (-) / above (+), z (cm)", equal=True, tick_target=12)

    # Ice surface (below it nothing is physical) and the virtual net opening (Fig. 6 / Fig. 9).
    if ax.y0 < -h_cm < ax.y1:
        d.add(Rect(ax.left, ax.bottom, ax.width, ax.py(-h_cm) - ax.bottom, fillColor=colors.HexColor(
            "#eef5fb"), strokeColor=None))
        d.add(Line(ax.left, ax.py(-h_cm), ax.left + ax.width, ax.py(-h_cm), strokeColor=ICE,
                   strokeWidth=2))
        d.add(String(ax.left + 4, ax.py(-h_cm) - 10, "ice surface", fontName=FONT, fontSize=7.5,
                     fillColor=colors.HexColor("#2e6f9e")))
    d.add(Rect(ax.px(net_x0), ax.py(net_z0), (net_x1 - net_x0) * scale, (net_z1 - net_z0) * scale,
               fillColor=None, strokeColor=colors.HexColor("#444444"), strokeWidth=1.4,
               strokeDashArray=[6, 3]))
    # Quadrant axes through the target centre.
    d.add(Line(ax.px(0), ax.bottom, ax.px(0), ax.bottom + ax.height, strokeColor=AXIS,
               strokeWidth=0.6))
    d.add(Line(ax.left, ax.py(0), ax.left + ax.width, ax.py(0), strokeColor=AXIS, strokeWidth=0.6))
    d.add(Circle(ax.px(0), ax.py(0), r_cm * scale, fillColor=TARGET_FILL,
                 strokeColor=colors.HexColor("#b8860b"), strokeWidth=1.0))
    for txt, fx, fy, anchor in (("Top left", 0.0, 1.0, "start"), ("Top right", 1.0, 1.0, "end"),
                                ("Bottom left", 0.0, 0.0, "start"),
                                ("Bottom right", 1.0, 0.0, "end")):
        x = ax.left + 5 if fx == 0 else ax.left + ax.width - 5
        floor = ax.py(-h_cm) if ax.y0 < -h_cm < ax.y1 else ax.bottom
        y = ax.bottom + ax.height - 11 if fy == 1 else floor + 4
        d.add(String(x, y, txt, fontName=FONT, fontSize=7.5, fillColor=AXIS, textAnchor=anchor))

    order = shot_types_of(pts)
    msize = 6.0
    for st in order:
        col, kind = type_style(st, order)
        sel = [p for p in pts if p.shot_type == st]
        if st in circles:
            c = circles[st]
            ring = _circle_pts(c.cx, c.cy, c.r)
            ring = [ax.px(v) if i % 2 == 0 else ax.py(v) for i, v in enumerate(ring)]
            d.add(PolyLine(ring, strokeColor=col, strokeWidth=0.8, strokeDashArray=[1.5, 2.5]))
        for p in sel:
            if measured:
                mx, mz = ax.px(100 * p.measured_x_m), ax.py(100 * p.measured_z_m)
                d.add(Line(ax.px(100 * p.x_m), ax.py(100 * p.z_m), mx, mz, strokeColor=INK,
                           strokeWidth=0.7, strokeDashArray=[1.2, 1.8]))
                d.add(Circle(mx, mz, msize / 2, fillColor=colors.white, strokeColor=INK, strokeWidth=0.9))
            d.add(marker(kind, ax.px(100 * p.x_m), ax.py(100 * p.z_m), msize, col))
    for st in ([] if measured else order):   # mean points of impact on top
        col, _ = type_style(st, order)
        sel = [p for p in pts if p.shot_type == st]
        mx = ax.px(100 * sum(p.x_m for p in sel) / len(sel))
        mz = ax.py(100 * sum(p.z_m for p in sel) / len(sel))
        d.add(Line(mx - 6, mz - 6, mx + 6, mz + 6, strokeColor=colors.black, strokeWidth=3.2))
        d.add(Line(mx - 6, mz + 6, mx + 6, mz - 6, strokeColor=colors.black, strokeWidth=3.2))
        d.add(Line(mx - 5, mz - 5, mx + 5, mz + 5, strokeColor=col, strokeWidth=1.8))
        d.add(Line(mx - 5, mz + 5, mx + 5, mz - 5, strokeColor=col, strokeWidth=1.8))

    items: list[tuple[object, str]] = []
    for st in order:
        col, kind = type_style(st, order)
        n = sum(1 for p in pts if p.shot_type == st)
        items.append((lambda dd, x, y, k=kind, c=col: dd.add(marker(k, x, y, 7, c)),
                      f"{st.capitalize()} shot (n = {n})"))
        if not measured:
            items.append((lambda dd, x, y, c=col: [dd.add(Line(x - 5, y - 5, x + 5, y + 5,
                          strokeColor=c, strokeWidth=1.8)), dd.add(Line(x - 5, y + 5, x + 5, y - 5,
                          strokeColor=c, strokeWidth=1.8))], f"{st} mean"))
    if measured:
        items.append((lambda dd, x, y: dd.add(Circle(x, y, 3, fillColor=colors.white, strokeColor=INK)),
                      "Measured M (dotted line to the model's E)"))
    items.append((lambda dd, x, y: dd.add(Circle(x, y, 5, fillColor=TARGET_FILL,
                  strokeColor=colors.HexColor("#b8860b"))),
                  f"Target \u00d8 {100 * target.diameter_m:.0f} cm"))
    items.append((lambda dd, x, y: dd.add(Line(x - 7, y, x + 7, y, strokeColor=colors.HexColor(
        "#444444"), strokeWidth=1.4, strokeDashArray=[4, 2])),
        f"Net opening {100 * NET_WIDTH_M:.0f} \u00d7 {100 * NET_HEIGHT_M:.0f} cm"))
    if not measured:
        items.append((lambda dd, x, y: dd.add(Line(x - 7, y, x + 7, y, strokeColor=AXIS,
                      strokeWidth=0.8, strokeDashArray=[1.5, 2.5])), "Grouping circle"))
    _legend(d, items, left, legend_h - 14, plot_w)
    if not pts:
        d.add(String(ax.left + ax.width / 2, ax.bottom + ax.height * 0.75, "No shots at this target",
                     fontName=FONT_BOLD, fontSize=11, fillColor=INK, textAnchor="middle"))
    return d


def trend_chart(sessions: Sequence[SessionAccuracy], metric: str, ylabel: str, width: float,
                height: float, *, y_floor: float | None = 0.0, y_ceiling: float | None = None
                ) -> Drawing:
    """One line per shot type x target (plus all shots) of a cell metric across sessions."""
    d = Drawing(width, height)
    keys: list[tuple[str, str]] = []
    for s in sessions:
        for c in s.cells:
            if (c.shot_type, c.target) not in keys:
                keys.append((c.shot_type, c.target))
    types = order_names((k[0] for k in keys), SHOT_TYPE_ORDER)
    tnames = order_names((k[1] for k in keys), TARGET_ORDER)
    keys.sort(key=lambda k: (types.index(k[0]), tnames.index(k[1])))
    series: list[tuple[str, list[float | None], colors.Color, str, tuple | None, float]] = []
    for st, tg in keys:
        vals = []
        for s in sessions:
            c = next((c for c in s.cells if (c.shot_type, c.target) == (st, tg)), None)
            v = getattr(c, metric) if c is not None and c.n else None
            vals.append(v if v is not None and math.isfinite(v) else None)
        col, kind = type_style(st, types)
        series.append((f"{st.capitalize()} {tg}", vals, col, kind,
                       TARGET_DASH[tnames.index(tg) % len(TARGET_DASH)], 1.2))
    overall = [getattr(s.overall, metric) if s.overall.n else None for s in sessions]
    series.append(("All shots", overall, colors.black, "square", None, 2.2))

    allv = [v for _, vals, *_ in series for v in vals if v is not None]
    lo = min(allv, default=0.0)
    hi = max(allv, default=1.0)
    if y_floor is not None:
        lo = min(lo, y_floor)
    pad = 0.08 * (hi - lo or 1.0)
    lo_p = lo if y_floor is not None and lo == y_floor else lo - pad
    hi_p = hi + pad
    if y_ceiling is not None:
        hi_p = min(max(hi_p, lo_p + 1e-6), y_ceiling * 1.05)
    n = len(sessions)
    left, right, bottom, top, legend_h = 56.0, 12.0, 34.0, 6.0, 20.0
    ax = Axes(left, bottom + legend_h, width - left - right, height - bottom - top - legend_h,
              -0.5, n - 0.5, lo_p, hi_p)
    ax.draw_frame(d, "", ylabel, xticks=False)
    every = max(1, math.ceil(n / 10))
    for i, s in enumerate(sessions):
        if i % every == 0 or i == n - 1:
            d.add(String(ax.px(i), ax.bottom - 10, s.label, fontName=FONT, fontSize=7.5,
                         fillColor=INK, textAnchor="middle"))
            d.add(String(ax.px(i), ax.bottom - 19, f"n = {s.overall.n}", fontName=FONT,
                         fontSize=6.5, fillColor=AXIS, textAnchor="middle"))
    items: list[tuple[object, str]] = []
    for name, vals, col, kind, dash, lw in series:
        run: list[float] = []
        for i, v in enumerate(vals):
            if v is not None:
                run += [ax.px(i), ax.py(v)]
        if len(run) >= 4:
            d.add(PolyLine(run, strokeColor=col, strokeWidth=lw,
                           strokeDashArray=list(dash) if dash else None))
        for i, v in enumerate(vals):
            if v is not None:
                d.add(marker(kind, ax.px(i), ax.py(v), 5.5, col))
        items.append((lambda dd, x, y, c=col, k=kind, ds=dash, w=lw: [
            dd.add(Line(x - 8, y, x + 8, y, strokeColor=c, strokeWidth=w,
                        strokeDashArray=list(ds) if ds else None)),
            dd.add(marker(k, x, y, 5, c))], name))
    _legend(d, items, left, 6, ax.width)
    return d


def bland_altman_chart(ba: BlandAltman, title: str, width: float, height: float) -> Drawing:
    """D against M (cm) with the bias line, the bias +/- 1.96 SD limits and the regression line."""
    d = Drawing(width, height)
    m = [100 * v for v in ba.measured_m]
    dd = [100 * v for v in ba.difference_m]
    lines = [100 * v for v in (ba.bias_m, ba.loa_lower_m, ba.loa_upper_m) if math.isfinite(v)]
    ys = dd + lines
    y_lo, y_hi = (min(ys), max(ys)) if ys else (-1.0, 1.0)
    x_lo, x_hi = (min(m), max(m)) if m else (-1.0, 1.0)
    ypad = 0.12 * (y_hi - y_lo or 2.0)
    xpad = 0.06 * (x_hi - x_lo or 2.0)
    left, right, bottom, top = 48.0, 62.0, 38.0, 20.0
    ax = Axes(left, bottom, width - left - right, height - bottom - top,
              x_lo - xpad, x_hi + xpad, y_lo - ypad, y_hi + ypad)
    axis = ba.axis.upper()
    ax.draw_frame(d, f"Measured position M{axis.lower()} (cm)",
                  f"Error D{axis.lower()} = E - M (cm)", tick_target=5)
    d.add(String(left, height - 13, f"{title} (n = {ba.n})", fontName=FONT_BOLD, fontSize=9.5,
                 fillColor=INK))
    if math.isfinite(ba.bias_m):
        specs = [(ba.bias_m, "bias", colors.HexColor("#1f5fbf"), None, 1.4)]
        if math.isfinite(ba.sd_m):
            specs += [(ba.loa_upper_m, "+1.96 SD", colors.HexColor("#c0392b"), [5, 3], 1.1),
                      (ba.loa_lower_m, "-1.96 SD", colors.HexColor("#c0392b"), [5, 3], 1.1)]
        for v, name, col, dash, lw in specs:
            y = ax.py(100 * v)
            d.add(Line(ax.left, y, ax.left + ax.width, y, strokeColor=col, strokeWidth=lw,
                       strokeDashArray=dash))
            d.add(String(ax.left + ax.width + 3, y + 1, name, fontName=FONT, fontSize=7,
                         fillColor=col))
            d.add(String(ax.left + ax.width + 3, y - 7.5, f"{100 * v:.2f} cm",
                         fontName=FONT, fontSize=7, fillColor=col))
    if math.isfinite(ba.slope) and m:
        mbar = sum(m) / len(m)
        xa, xb = ax.x0, ax.x1
        ya = 100 * ba.intercept_m + ba.slope * (xa - mbar)
        yb = 100 * ba.intercept_m + ba.slope * (xb - mbar)
        if ax.y0 <= ya <= ax.y1 and ax.y0 <= yb <= ax.y1:
            d.add(Line(ax.px(xa), ax.py(ya), ax.px(xb), ax.py(yb), strokeColor=colors.HexColor(
                "#2e8b57"), strokeWidth=1.0, strokeDashArray=[1.5, 2]))
    for x, y in zip(m, dd):
        d.add(Circle(ax.px(x), ax.py(y), 2.3, fillColor=colors.HexColor("#555555"),
                     strokeColor=None))
    if not m:
        d.add(String(ax.left + ax.width / 2, ax.bottom + ax.height / 2, "no measured shots",
                     fontName=FONT, fontSize=9, fillColor=INK, textAnchor="middle"))
    return d
