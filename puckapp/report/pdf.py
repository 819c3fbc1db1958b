"""The Shot Accuracy Report PDF (after thesis Appendix B), laid out with ReportLab Platypus.

Player report (the default, 1-2 pages): header, a headline in plain words, the target faces and
where the misses went, the per-condition table, the trend across sessions, definitions.
Staff report (`staff=True`): the same pages, then the shots left out and why, study averages,
model validation (thesis Tables 3-4, paired t, Welch's t for handedness), Bland-Altman plots and
Fig. 6 (estimate E joined to the measured M).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from reportlab.lib import colors
from reportlab.lib.enums import TA_CENTER, TA_LEFT
from reportlab.lib.pagesizes import A4, letter
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.pdfgen.canvas import Canvas
from reportlab.platypus import (
    CondPageBreak, KeepTogether, PageBreak, Paragraph, SimpleDocTemplate, Spacer, Table, TableStyle,
)

from puckapp import __version__
from puckapp.analysis.accuracy import (
    QUADRANT_KEYS, SHOT_TYPE_ORDER, AccuracyCell, ShotPoint, accuracy_cell, accuracy_table,
    order_names, quadrant_counts, session_trend, study_average_table,
)
from puckapp.analysis.validation import HandednessTest, ValidationSummary, validate
from puckapp.errors import PuckappError
from puckapp.report.charts import (
    bland_altman_chart, face_layout, face_legend, shot_face, trend_chart,
)
from puckapp.report.headline import SMALL_N, headline_lines
from puckapp.report.model import ReportData, TargetSpec
from puckapp.report.text import (
    DASH, FONT, FONT_BOLD, date_span, draw_text, ellipsize, fmt, fmt_p, fmt_t, hand_text, kmh, markup,
    nice_date, plural, register_fonts, runs, wrap_path,
)

HEAD_BG = colors.HexColor("#dfe7f1")
BAND = colors.HexColor("#1f3b5c")
HEADLINE_BG = colors.HexColor("#f3f6fa")
RULE = colors.HexColor("#9aa5b1")
ZEBRA = colors.HexColor("#f6f8fa")
MUTED = colors.HexColor("#5f6b77")

STYLE: dict[str, ParagraphStyle] = {}


def _styles() -> dict[str, ParagraphStyle]:
    if not STYLE:
        register_fonts()
        STYLE.update({
            "title": ParagraphStyle("title", fontName=FONT_BOLD, fontSize=17, leading=21,
                                    textColor=BAND),
            "kind": ParagraphStyle("kind", fontName=FONT, fontSize=9, leading=11, textColor=MUTED,
                                   alignment=2),
            "name": ParagraphStyle("name", fontName=FONT_BOLD, fontSize=13, leading=16.5),
            "h1": ParagraphStyle("h1", fontName=FONT_BOLD, fontSize=14, leading=17,
                                 spaceAfter=2, textColor=BAND),
            "h2": ParagraphStyle("h2", fontName=FONT_BOLD, fontSize=11.5, leading=14,
                                 spaceBefore=7, spaceAfter=3, textColor=BAND),
            "h3": ParagraphStyle("h3", fontName=FONT_BOLD, fontSize=9.5, leading=12, spaceBefore=3,
                                 spaceAfter=2),
            "body": ParagraphStyle("body", fontName=FONT, fontSize=9.5, leading=12.5),
            "small": ParagraphStyle("small", fontName=FONT, fontSize=7.8, leading=10,
                                    spaceAfter=2, alignment=TA_LEFT, textColor=colors.HexColor("#333333")),
            "cell": ParagraphStyle("cell", fontName=FONT, fontSize=8.6, leading=10.6),
            "cellc": ParagraphStyle("cellc", fontName=FONT, fontSize=8.6, leading=10.6,
                                    alignment=TA_CENTER),
            "key": ParagraphStyle("key", fontName=FONT_BOLD, fontSize=8.6, leading=10.6,
                                  textColor=MUTED),
            "hl_key": ParagraphStyle("hl_key", fontName=FONT_BOLD, fontSize=9.5, leading=12.5),
            "hl": ParagraphStyle("hl", fontName=FONT, fontSize=9.5, leading=12.5),
            "th": ParagraphStyle("th", fontName=FONT_BOLD, fontSize=8.4, leading=10,
                                 alignment=TA_CENTER),
            "thl": ParagraphStyle("thl", fontName=FONT_BOLD, fontSize=8.4, leading=10),
            "face": ParagraphStyle("face", fontName=FONT_BOLD, fontSize=9, leading=11),
        })
    return STYLE


def P(text: str, style: str = "body") -> Paragraph:
    """A Paragraph of markup (callers escape user text with text.markup)."""
    return Paragraph(text, _styles()[style])


QUADRANT_LABELS = {"on_target": "On target", "top_left": "Top left", "top_right": "Top right",
                   "bottom_left": "Bottom left", "bottom_right": "Bottom right",
                   "missed_net": "Missed the net"}

DEFINITIONS: tuple[tuple[str, str], ...] = (
    ("Left\u2013right, vertical", "where a shot crosses the target plane, from the target's "
     "centre as the shooter sees it: negative is left of / below the centre, positive right of / "
     "above it."),
    ("Mean radial distance", "average straight-line distance from the centre."),
    ("Grouping", "diameter of the smallest circle that holds every shot (0 for one shot)."),
    ("SD", "standard deviation: how far shots typically scatter around their own average. "
     "RMS radial distance combines the average miss and the scatter: the square root of the mean "
     "squared distance from the centre."),
    ("On target", "the shot's distance from the centre is no more than the target's radius "
     "(the edge counts as on target)."),
    ("Quadrants", "misses inside the net by where they pass the centre (level with it counts as "
     "top, in line with it as right); misses outside the 183 \u00d7 122 cm opening count as "
     "missed the net."),
    ("Speed", "puck speed at release, m/s (km/h in brackets)."),
)

METRIC_ROWS: tuple[tuple[str, str, int], ...] = (
    ("Shots (n)", "n", 0),
    ("On target (%)", "on_target_pct", 0),
    ("Mean left\u2013right (cm)", "mean_lr_cm", 1),
    ("Mean vertical (cm)", "mean_vertical_cm", 1),
    ("Mean radial distance (cm)", "mean_radial_cm", 1),
    ("Grouping (cm)", "grouping_cm", 1),
    ("SD left\u2013right (cm)", "sd_lr_cm", 1),
    ("SD vertical (cm)", "sd_vertical_cm", 1),
    ("RMS radial distance (cm)", "rms_radial_cm", 1),
    ("Mean shot speed, m/s (km/h)", "mean_speed_mps", 1),
)


# ----------------------------------------------------------------------------- tables

def _layout(pad: float = 0.0, *extra: tuple) -> TableStyle:
    """The style of a table used for layout only: the report font, no side padding."""
    return TableStyle([("FONT", (0, 0), (-1, -1), FONT, 8.6),
                       ("LEFTPADDING", (0, 0), (-1, -1), 0), ("RIGHTPADDING", (0, 0), (-1, -1), 0),
                       ("TOPPADDING", (0, 0), (-1, -1), pad), ("BOTTOMPADDING", (0, 0), (-1, -1), pad),
                       *extra])


def _table_style(header_rows: int, nrows: int) -> TableStyle:
    cmds = [
        ("FONT", (0, 0), (-1, -1), FONT, 8.6),
        ("BACKGROUND", (0, 0), (-1, header_rows - 1), HEAD_BG),
        ("ALIGN", (1, 0), (-1, -1), "CENTER"),
        ("VALIGN", (0, 0), (-1, -1), "MIDDLE"),
        ("LINEBELOW", (0, header_rows - 1), (-1, header_rows - 1), 0.8, RULE),
        ("BOX", (0, 0), (-1, -1), 0.8, RULE),
        ("INNERGRID", (0, header_rows), (-1, -1), 0.25, colors.HexColor("#d0d6dd")),
        ("TOPPADDING", (0, 0), (-1, -1), 1.7),
        ("BOTTOMPADDING", (0, 0), (-1, -1), 1.7),
    ]
    for r in range(header_rows, nrows):
        if (r - header_rows) % 2 == 1:
            cmds.append(("BACKGROUND", (0, r), (-1, r), ZEBRA))
    return TableStyle(cmds)


def _columns(points: Sequence[ShotPoint], targets: Sequence[TargetSpec]) -> list[tuple[str, str]]:
    """(shot type, target) columns that have shots, wrist before slap, targets in report order."""
    have = {(p.shot_type, p.target) for p in points}
    types = order_names([p.shot_type for p in points], SHOT_TYPE_ORDER)
    return [(st, t.name) for st in types for t in targets if (st, t.name) in have]


def _cell_value(c: AccuracyCell | None, attr: str, nd: int) -> str:
    if c is None or not c.n:
        return DASH
    v = getattr(c, attr)
    if attr == "mean_speed_mps":
        return DASH if not math.isfinite(v) else f"{fmt(v, 1)} ({fmt(kmh(v), 0)})"
    return fmt(v, nd)


def metrics_table(points: Sequence[ShotPoint], targets: Sequence[TargetSpec], width: float,
                  *, cells: Sequence[AccuracyCell] | None = None) -> Table:
    """Metric rows x (shot type, target) columns, plus all shots together."""
    columns = _columns(points, targets)
    by_key = {(c.shot_type, c.target): c for c in (cells if cells is not None else accuracy_table(points))}
    overall = accuracy_cell(list(points), "all", "all")
    with_all = len(columns) > 1
    head = [P("", "thl")] + [P(markup(f"{st.capitalize()} {tg}", True), "th") for st, tg in columns]
    if with_all:
        head.append(P("All shots", "th"))
    rows = [head]
    for label, attr, nd in METRIC_ROWS:
        row = [label] + [_cell_value(by_key.get(k), attr, nd) for k in columns]
        if with_all:
            row.append(_cell_value(overall, attr, nd))
        rows.append(row)
    label_w = min(150.0, width * 0.3)
    ncol = len(columns) + (1 if with_all else 0)
    col_w = (width - label_w) / max(ncol, 1)
    t = Table(rows, colWidths=[label_w] + [col_w] * ncol, repeatRows=1)
    style = _table_style(1, len(rows))
    if with_all:
        style.add("LINEBEFORE", (-1, 0), (-1, -1), 0.8, RULE)
        style.add("FONT", (-1, 1), (-1, -1), FONT_BOLD, 8.6)
    t.setStyle(style)
    return t


def quadrant_table(points: Sequence[ShotPoint], targets: Sequence[TargetSpec], width: float) -> Table:
    """Share (and count) of shots per category, per column and for all shots."""
    columns = _columns(points, targets)
    groups = [[p for p in points if (p.shot_type, p.target) == key] for key in columns]
    with_all = len(columns) > 1
    if with_all:
        groups.append(list(points))
    head = [P("% of shots (count)", "thl")] + \
        [P(markup(f"{st.capitalize()} {tg}", True), "th") for st, tg in columns]
    if with_all:
        head.append(P("All shots", "th"))
    counts = [quadrant_counts(g) for g in groups]
    rows = [head]
    for k in QUADRANT_KEYS:
        rows.append([QUADRANT_LABELS[k]] + [f"{fmt(100.0 * c[k] / len(g), 0)} % ({c[k]})"
                                            for g, c in zip(groups, counts)])
    label_w = min(150.0, width * 0.3)
    ncol = len(groups)
    t = Table(rows, colWidths=[label_w] + [(width - label_w) / max(ncol, 1)] * ncol)
    style = _table_style(1, len(rows))
    if with_all:
        style.add("LINEBEFORE", (-1, 0), (-1, -1), 0.8, RULE)
        style.add("FONT", (-1, 1), (-1, -1), FONT_BOLD, 8.6)
    t.setStyle(style)
    return t


def simple_table(rows: list[list[str]], col_widths: Sequence[float], header_rows: int = 1,
                 font_size: float = 8.4, wrap: bool = False) -> Table:
    """A numeric table whose header cells (and, with wrap, body cells) wrap instead of overflowing."""
    head = [[P(markup(c, True), "th") for c in r] for r in rows[:header_rows]]
    body = rows[header_rows:]
    if wrap:   # a Paragraph cell (say, a wrapped file name) is taken as it is
        body = [[c if isinstance(c, Paragraph) else P(markup(c), "cell") for c in r] for r in body]
    else:   # text that needs a CJK font (say, a target's name) goes through a Paragraph
        body = [[c if all(f == FONT for f, _ in runs(c)) else P(markup(c), "cellc") for c in r]
                for r in body]
    t = Table(head + body, colWidths=list(col_widths), repeatRows=header_rows)
    style = _table_style(header_rows, len(rows))
    style.add("FONT", (0, header_rows), (-1, -1), FONT, font_size)
    if wrap:
        style.add("VALIGN", (0, 0), (-1, -1), "TOP")
    t.setStyle(style)
    return t


# ----------------------------------------------------------------------------- header, headline

def _kv_table(rows: list[tuple[str, str | list]], width: float) -> Table:
    key_w = 62.0
    t = Table([[P(k, "key"), v if isinstance(v, list) else P(v, "cell")] for k, v in rows],
              colWidths=[key_w, width - key_w])
    t.setStyle(_layout(1.0, ("VALIGN", (0, 0), (-1, -1), "TOP"),
                       ("RIGHTPADDING", (0, 0), (-1, -1), 6)))
    return t


def _targets_text(targets: Sequence[TargetSpec]) -> str:
    if not targets:
        return DASH
    sizes = {(t.diameter_m, t.height_m) for t in targets}
    if len(sizes) == 1:
        names = " and ".join(markup(t.name) for t in targets) if len(targets) <= 3 else \
            ", ".join(markup(t.name) for t in targets)
        dia, h = next(iter(sizes))
        return f"{names}: \u00d8 {fmt(100 * dia, 0)} cm, centre {fmt(100 * h, 0)} cm above the ice"
    return "; ".join(f"{markup(t.name)}: \u00d8 {fmt(100 * t.diameter_m, 0)} cm, centre "
                     f"{fmt(100 * t.height_m, 0)} cm up" for t in targets)


def _excluded_summary(data: ReportData) -> str:
    if not data.excluded:
        return ""
    reasons = Counter(_short_reason(e) for e in data.excluded)
    parts = ", ".join(f"{r} ({n})" for r, n in reasons.most_common())
    return f"; {len(data.excluded)} not analysed: {markup(parts)}"


def _short_reason(e) -> str:
    """The reason's kind: the text before its first colon ('insufficient data')."""
    if e.status == "error":
        return "unreadable"
    first = e.reasons[0] if e.reasons else "excluded"
    return first.split(":", 1)[0].strip() or "excluded"


def _model_markup(text: str) -> str:
    """The Model line with coefficient names set as C with a subscript (C_L -> C<sub>L</sub>)."""
    out = markup(text)
    for k in "LDM":
        out = out.replace(f"C_{k}", f"C<sub>{k}</sub>")
    return out


def header_section(data: ReportData, width: float) -> list:
    kind = "Staff report" if data.staff else "Player report"
    band = Table([[P(markup(data.title), "title"), P(kind, "kind")]],
                 colWidths=[width * 0.7, width * 0.3])
    band.setStyle(_layout(0.0, ("VALIGN", (0, 0), (-1, -1), "BOTTOM"),
                          ("LINEBELOW", (0, 0), (-1, 0), 1.4, BAND),
                          ("BOTTOMPADDING", (0, 0), (-1, -1), 4)))
    ident = [f"player {data.player_id}"] if data.player_id is not None else []
    if (data.handedness or "").upper() in ("L", "R"):
        ident.append(f"shoots {hand_text(data.handedness).lower()}")
    who = [P(markup(data.player or DASH, True), "name")]
    if ident:
        who.append(P(" \u00b7 ".join(ident), "cell"))
    dates = data.resolved_sessions()
    rows = [("Player", who),
            ("Sessions" if len(dates) != 1 else "Session", markup(data.scope) if data.scope
             else date_span(dates)),
            ("Facility", markup(data.facility) if data.facility else DASH)]
    if data.air_conditions:
        rows.append(("Conditions", "<br/>".join(markup(a) for a in data.air_conditions)))
    rows.append(("Targets", _targets_text(data.resolved_targets())))
    n = len(data.points)
    rows.append(("Shots", f"{plural(n, 'analysed shot')}{_excluded_summary(data)}"))
    # The model behind the numbers (issue 11 adds the calibration profile in use here).
    rows.append(("Model", _model_markup(data.model) if data.model else "puckapp 6-DOF flight model"))
    return [band, Spacer(1, 5), _kv_table(rows, width), Spacer(1, 6)]


def headline_section(data: ReportData, width: float) -> list:
    targets = data.resolved_targets()
    dias = {t.diameter_m for t in targets}
    target_text = (f"{fmt(100 * next(iter(dias)), 0)} cm target" if len(dias) == 1 else "target")
    lines = headline_lines(list(data.points), list(data.resolved_history()), target_text=target_text,
                           accuracy=position_errors(data))
    rows = [[P(markup(k), "hl_key"), P(markup(v), "hl")] for k, v in lines]
    t = Table(rows, colWidths=[104.0, width - 104.0])
    t.setStyle(TableStyle([("FONT", (0, 0), (-1, -1), FONT, 8.6),
                           ("BACKGROUND", (0, 0), (-1, -1), HEADLINE_BG),
                           ("BOX", (0, 0), (-1, -1), 0.8, RULE),
                           ("LINEBEFORE", (0, 0), (0, -1), 3.0, BAND),
                           ("VALIGN", (0, 0), (-1, -1), "TOP"),
                           ("TOPPADDING", (0, 0), (-1, -1), 2.0),
                           ("BOTTOMPADDING", (0, 0), (-1, -1), 2.0),
                           ("TOPPADDING", (0, 0), (-1, 0), 5.0),
                           ("BOTTOMPADDING", (0, -1), (-1, -1), 5.0),
                           ("LEFTPADDING", (0, 0), (0, -1), 8.0)]))
    return [t]


# ----------------------------------------------------------------------------- faces

def faces_block(points: Sequence[ShotPoint], targets: Sequence[TargetSpec], width: float,
                max_height: float, *, measured: bool = False, per_row: int = 2,
                edge_cm: dict | None = None, link_scale: float | None = None) -> list:
    """Target faces in rows of per_row at one shared scale, a title over each, one legend below."""
    per_row = max(1, min(per_row, len(targets)))
    cell_w = width / per_row
    lay = face_layout(points, targets, cell_w, max_height, measured=measured)
    k = 1.0
    if measured and link_scale is None:
        k = link_magnification([p for p in points if p.has_measurement], lay.scale)
    cells = []
    for i, t in enumerate(targets):
        sel = [p for p in points if p.target == t.name and (p.has_measurement or not measured)]
        kinds = Counter(p.shot_type for p in sel)
        split = ", ".join(f"{k} {kinds[k]}" for k in order_names(kinds, SHOT_TYPE_ORDER))
        title = f"{markup(t.name.capitalize(), True)} target \u00b7 {plural(len(sel), 'shot')}" + \
            (f" ({split})" if len(kinds) > 1 else "")
        cells.append([P(title, "face"), shot_face(points, t, lay, measured=measured,
                                                  ylabel=i % per_row == 0, edge_cm=edge_cm,
                                                  link_scale=k)])
    rows = []
    for i in range(0, len(cells), per_row):
        chunk = cells[i:i + per_row]
        rows.append([c[0] for c in chunk] + [""] * (per_row - len(chunk)))
        rows.append([c[1] for c in chunk] + [""] * (per_row - len(chunk)))
    t = Table(rows, colWidths=[cell_w] * per_row)
    t.setStyle(_layout(1.0, ("VALIGN", (0, 0), (-1, -1), "TOP")))
    out: list = [t, face_legend(points, targets, width, measured=measured, edge_cm=edge_cm)]
    if k != 1.0:
        out.insert(0, P(f"<b>E\u2013M links drawn {fmt(k, 0)} \u00d7 their length</b> (each E is placed "
                        f"at M + {fmt(k, 0)} (E \u2212 M)): at whole-net scale the model error of about "
                        f"{fmt(_median_link_cm(points), 1)} cm would not show. The Bland\u2013Altman plots "
                        "give the errors at true size.", "small"))
    return out


LINK_SCALES = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
LINK_MIN_PT = 9.0          # a median E-M link drawn shorter than this is magnified


def _median_link_cm(points: Sequence[ShotPoint]) -> float:
    d = [100 * math.hypot(p.x_m - p.measured_x_m, p.z_m - p.measured_z_m) for p in points if p.has_measurement]
    return float(sorted(d)[len(d) // 2]) if d else math.nan


def link_magnification(points: Sequence[ShotPoint], pt_per_cm: float) -> float:
    """The smallest factor of LINK_SCALES that draws the median E-M link at least LINK_MIN_PT long."""
    med = _median_link_cm(points)
    if not math.isfinite(med) or med <= 0:
        return 1.0
    return next((k for k in LINK_SCALES if med * k * pt_per_cm >= LINK_MIN_PT), LINK_SCALES[-1])


def position_errors(data: ReportData) -> dict:
    """The position error (cm) per (shot type, target) of the report's shots: the validated MAE of
    the report's sessions, else the thesis's (analysis.validation.position_accuracy)."""
    from puckapp.analysis.validation import position_accuracy

    return position_accuracy(data.points, data.study_points or data.points)


def faces_section(data: ReportData, width: float, max_height: float) -> list:
    targets = list(data.resolved_targets())
    edge_cm = {k: a.error_cm for k, a in position_errors(data).items()}
    out: list = [P("Where the shots went", "h2"),
                 P("Each face shows the target as the shooter sees it, in cm from its centre, "
                   "every face at the same scale. Large hollow markers: the average point of "
                   "impact of each shot type; solid and dotted ellipses: where about 39 % (1σ) and "
                   "86 % (2σ) of that type's shots land, from their covariance. An orange ring: a "
                   "shot within the position error of the target's edge (on the edge).", "small")]
    for i in range(0, len(targets), 4):
        page = targets[i:i + 4]
        if i:
            out += [PageBreak(), P("Where the shots went (continued)", "h2")]
        h = max_height if len(page) <= 2 else max_height * 0.9
        out.append(KeepTogether(faces_block(data.points, page, width, h, edge_cm=edge_cm)))
    return out


# ----------------------------------------------------------------------------- coach's figures

def _pm(ms: tuple[float, float], nd: int) -> str:
    m, sd = ms
    if not math.isfinite(m):
        return DASH
    return fmt(m, nd) if not math.isfinite(sd) else f"{fmt(m, nd)} \u00b1 {fmt(sd, nd)}"


def coach_sections(data: ReportData, width: float) -> list:
    """Thesis Table 2's launch figures per shot type; speed against accuracy; first against last."""
    from puckapp.analysis.coach import first_last, launch_table, speed_accuracy
    from puckapp.report.charts import speed_chart

    pts = list(data.points)
    rows = [["Shot type", "n", "Speed (m/s)", "Speed (km/h)", "Spin (rev/s)",
             "Advance ratio", "Angle of attack (\u00b0)"]]
    for r in launch_table(pts):
        kmh_ms = (kmh(r.speed_mps[0]), kmh(r.speed_mps[1]) if math.isfinite(r.speed_mps[1]) else math.nan)
        rows.append([_cap(r.shot_type) + ("" if r.shot_type == "all" else " shots") if r.shot_type != "all"
                     else "All shots", str(r.n), _pm(r.speed_mps, 1), _pm(kmh_ms, 0), _pm(r.spin_rps, 1),
                     _pm(r.advance_ratio, 2), _pm(r.aoa_deg, 1)])
    w = width / 7
    out: list = [KeepTogether([
        P("Launch: speed, spin and angle of attack (thesis Table 2)", "h2"),
        simple_table(rows, [w * 1.1, w * 0.5, w * 1.1, w * 1.0, w * 1.0, w * 1.1, w * 1.2]),
        P("Mean \u00b1 SD at release. Advance ratio: the puck's rim speed over its flight speed "
          "(2\u03c0 r \u00d7 spin / speed).", "small")])]
    if len(pts) < 3:
        return out
    sa = speed_accuracy(pts)
    if math.isfinite(sa.r):
        chance = sa.p >= 0.05
        link = ("no clear link: within chance" if chance else
                ("faster shots landed farther from the centre" if sa.r > 0
                 else "faster shots landed closer to the centre"))
        speed_text = (f"Across {plural(sa.n, 'shot')}, r = {fmt(sa.r, 2)} between launch speed and the "
                      f"distance from the centre (p = {fmt(sa.p, 2)}): {link}"
                      + ("." if chance else f", {fmt(abs(sa.slope_cm_per_mps), 1)} cm per m/s."))
    else:
        speed_text = "The speeds do not vary enough to compare."
    fl = first_last(pts)
    side: list = [P("<b>Speed and accuracy.</b> " + speed_text, "small"), Spacer(1, 4)]
    if fl is not None:
        chance = not (fl.p_on_target < 0.05 or fl.p_distance < 0.05)
        side += [P("<b>First against last shots</b> of each session (its first and its last half, in the "
                   "order taken):", "small"),
                 simple_table([["", "n", "On target", "Distance (cm)"],
                               ["First half", str(fl.first.n), f"{fmt(fl.first.on_target_pct, 0)} %",
                                fmt(fl.first.mean_radial_cm, 1)],
                               ["Last half", str(fl.last.n), f"{fmt(fl.last.on_target_pct, 0)} %",
                                fmt(fl.last.mean_radial_cm, 1)]],
                              [width * 0.13, width * 0.07, width * 0.11, width * 0.13]),
                 P(("Within chance" if chance else "More than chance") +
                   f" (Fisher's exact p = {fmt(fl.p_on_target, 2)}, Welch's t-test p = "
                   f"{fmt(fl.p_distance, 2)}): " + ("no sign of tiring or warming up." if chance else
                                                    "the shots changed within the session."), "small")]
    cw = width * 0.48
    body = Table([[speed_chart(pts, cw, 150), side]], colWidths=[cw + 8, width - cw - 8])
    body.setStyle(_layout(0.0, ("VALIGN", (0, 0), (-1, -1), "TOP")))
    out.append(KeepTogether([P("Speed against accuracy, first against last shots", "h2"), body]))
    return out


def type_progress_section(data: ReportData, width: float) -> list:
    """On target, distance and spread per session and shot type (the player's sessions to the last)."""
    from puckapp.analysis.coach import progress_by_type

    rows_p = progress_by_type([p for p in data.resolved_history() if p.session_date])
    if len({r.date for r in rows_p}) < 2:
        return []
    rows = [["Session", "Shot type", "n", "On target", "Distance from centre (cm)", "Spread (cm)"]]
    for r in rows_p:
        rows.append([nice_date(r.date), _cap(r.shot_type), str(r.n), f"{fmt(r.on_target_pct, 0)} %",
                     fmt(r.mean_radial_cm, 1), fmt(r.spread_cm, 1)])
    w = width / 6
    return [KeepTogether([P("Progress by shot type", "h2"),
                          simple_table(rows, [w * 1.1, w * 0.9, w * 0.5, w * 0.9, w * 1.5, w * 1.1]),
                          P("Spread: the typical scatter around the session's own average, "
                            "\u221a((SD left\u2013right\u00b2 + SD up\u2013down\u00b2) / 2).", "small")])]


PER_SHOT_PLAYER_MAX = 60    # the player report lists its latest session's shots up to this many


def per_shot_section(data: ReportData, width: float, *, every: bool = False) -> list:
    """The shots one by one: number, date, type, target, speed, position, distance, on target.
    The player report lists its latest session's (up to PER_SHOT_PLAYER_MAX); every=True lists all."""
    from puckapp.analysis.validation import on_the_edge

    errs = {k: a.error_cm for k, a in position_errors(data).items()}
    latest = max((p.session_date for p in data.points), default="")
    shots = list(enumerate(data.points, 1))
    if not every:
        shots = [(i, p) for i, p in shots if p.session_date == latest]
        if len(shots) > PER_SHOT_PLAYER_MAX:
            return [P("Every shot", "h2"),
                    P(f"The latest session has {plural(len(shots), 'shot')}: the table of every shot is "
                      "in the staff report (--staff).", "small")]
    rows = [["#", "Date", "Type", "Target", "Speed (km/h)", "Left\u2013right (cm)", "Vertical (cm)",
             "Distance (cm)", "On target"]]
    for i, p in shots:
        call = "yes" if p.on_target else "no"
        if (p.shot_type, p.target) in errs and on_the_edge(p, errs[(p.shot_type, p.target)]):
            call = f"on the edge ({call})"
        rows.append([str(i), nice_date(p.session_date) if p.session_date else DASH, p.shot_type, p.target,
                     fmt(kmh(p.speed_mps), 0) if math.isfinite(p.speed_mps) else DASH,
                     fmt(100 * p.x_m, 1), fmt(100 * p.z_m, 1), fmt(100 * p.radial_m, 1), call])
    w = width / 9
    title = "Every shot" if every or len({p.session_date for p in data.points}) <= 1 else \
        f"Every shot of the latest session ({nice_date(latest)})"
    return [CondPageBreak(120), P(title, "h2"),
            P("In the order taken. On the edge: within the position error of the target's edge "
              "(the headline's Accuracy line), so the call in brackets could go either way.", "small"),
            simple_table(rows, [w * 0.45, w * 1.05, w * 0.8, w * 0.8, w * 1.0, w * 1.1, w * 1.0, w * 1.0,
                                w * 1.8], font_size=7.8)]


# ----------------------------------------------------------------------------- trend

def trend_section(data: ReportData, width: float) -> list:
    history = list(data.resolved_history())
    trend = session_trend(p for p in history if p.session_date)
    out: list = [P("Progress across sessions", "h2")]
    if len(trend) < 2:
        out.append(P("The progress charts appear from the player's second session on.", "small"))
        return out
    current = frozenset(p.session_date for p in data.points)
    if current >= {t.date for t in trend}:
        current = frozenset()        # every session is the report's own: nothing to pick out
    cw = width / 2
    charts = Table([[trend_chart(trend, "on_target", "On target (%)", cw - 4, 150, current=current,
                                 small_n=SMALL_N),
                     trend_chart(trend, "radial", "Average distance from the centre (cm)", cw - 4,
                                 150, current=current, small_n=SMALL_N)]],
                   colWidths=[cw, cw])
    charts.setStyle(_layout(3.0))
    notes = ("All of a session's shots together, oldest session on the left; bars are 95 % "
             "intervals (Wilson for the on-target share, Student's t for the distance).")
    small = [t for t in trend if t.n < SMALL_N]
    if small:
        notes += (f" Hollow points: sessions with fewer than {SMALL_N} shots "
                  f"({', '.join(nice_date(t.date) for t in small)}); their values can swing a lot "
                  "by chance, so read them with care.")
    if current and len(trend) > len(current):
        notes += " Earlier sessions are shown for context."
    return out + [charts, P(notes, "small")]


def definitions_section() -> list:
    return [P("What the numbers mean", "h3"),
            *[P(f"<b>{k}:</b> {v}", "small") for k, v in DEFINITIONS]]


# ----------------------------------------------------------------------------- staff pages

def excluded_section(data: ReportData, width: float) -> list:
    out: list = [P("Shots not in the numbers", "h2")]
    if not data.excluded:
        return out + [P("Every recorded shot of this report was analysed.", "small")]
    rows = [["File (shot id)", "Date", "Type", "Target", "Status", "Reason"]]
    w = width
    for e in data.excluded:
        name = e.file + (f" (shot {e.shot_id})" if e.shot_id is not None else "")
        rows.append([P(wrap_path(name, 8.6, w * 0.21 - 12), "cell"), nice_date(e.date), e.shot_type,
                     e.target, e.status, "; ".join(e.reasons) or DASH])
    out.append(simple_table(rows, [w * 0.21, w * 0.14, w * 0.08, w * 0.09, w * 0.11, w * 0.37],
                            wrap=True))
    return out


def study_section(data: ReportData, width: float) -> list:
    sp = list(data.study_points or ())
    players = {p.player for p in sp}
    targets = [t for t in data.resolved_targets() if any(p.target == t.name for p in sp)]
    return [
        P("Average values for all study participants", "h2"),
        metrics_table(sp, targets, width, cells=study_average_table(sp)),
        Spacer(1, 2),
        P(f"Pool: {markup(data.pool_text)}." if data.pool_text else
          f"Pool: the shots of all {plural(len(players), 'participant')} ({plural(len(sp), 'shot')}), "
          "this player included.", "small"),
    ]


def cm(x: float) -> str:
    """Metres as a cm table entry."""
    return fmt(100 * x, 2)


def mean_sd(mean: float, sd: float) -> str:
    """'mean ± SD' in cm; just the mean when SD is undefined, a dash when there is no mean."""
    if not math.isfinite(mean):
        return DASH
    return cm(mean) if not math.isfinite(sd) else f"{cm(mean)} \u00b1 {cm(sd)}"


def _cap(s: str) -> str:
    return "All" if s == "all" else s.capitalize()


def validation_section(v: ValidationSummary, width: float, frame_h: float,
                       study_handedness: Sequence[HandednessTest] = (), pool_text: str = "") -> list:
    many_targets = len({b.label for b in v.bland_altman if b.label != "all"}) > 1
    out: list = [
        P("Model validation", "h2"),
        P(f"For {plural(v.n, 'shot')} the puck position M was also measured (optical motion "
          "capture, the reference) on the target plane and compared with the model's estimate E. "
          "Error D = E \u2212 M: negative values mean the model placed the puck left of / below "
          "the measured position.", "small"),
        P("Mean absolute error (thesis Table 3)", "h3"),
    ]
    rows = [["Shot type", "Target", "n", "MAE X (cm)", "MAE Z (cm)", "MAE total (cm)",
             "Eval. distance (m)"]]
    mae = list(v.mae) + ([v.mae_all] if len(v.mae) > 1 else [])
    for c in mae:
        dist = fmt(c.mean_evaluation_y_m, 1)
        if c.shot_type == "all":   # the distances of the rows above, not their mean
            dist = ", ".join(sorted({fmt(r.mean_evaluation_y_m, 1) for r in v.mae
                                     if math.isfinite(r.mean_evaluation_y_m)}, key=float)) or DASH
        rows.append([_cap(c.shot_type) if c.shot_type != "all" else "All shots",
                     c.target.capitalize() if c.target != "all" else "", str(c.n),
                     cm(c.mae_x_m), cm(c.mae_z_m), cm(c.mae_total_m), dist])
    w = width / 7
    out += [simple_table(rows, [w * 1.1, w * 0.9, w * 0.6, w, w, w * 1.2, w * 1.2]), Spacer(1, 4)]

    out += [P("Bland\u2013Altman agreement (thesis Table 4, Appendix A)", "h3"),
            P("Limits of agreement = bias \u00b1 1.96 SD; proportional bias c from "
              "D = bias + c (M \u2212 mean M).", "small")]
    rows = [["Condition", "n", "Bias (cm)", "SD (cm)", "Lower 95 % (cm)", "Upper 95 % (cm)",
             "c \u00b1 SE", "p (c)"]]
    ordered = sorted((b for b in v.bland_altman if many_targets or b.label != "all"),
                     key=lambda b: (b.axis, b.label == "all"))
    for b in ordered:
        name = "All shots" if b.label == "all" else f"{b.label.capitalize()} shots"
        c_txt = DASH if not math.isfinite(b.slope) else f"{fmt(b.slope, 3)} \u00b1 {fmt(b.slope_stderr, 3)}"
        rows.append([f"{name} {DASH} {b.axis.upper()}", str(b.n), cm(b.bias_m), cm(b.sd_m),
                     cm(b.loa_lower_m), cm(b.loa_upper_m), c_txt, fmt_p(b.slope_p)])
    w = width / 8
    out += [simple_table(rows, [w * 1.6, w * 0.5, w * 0.9, w * 0.8, w * 1.1, w * 1.1, w * 1.2,
                                w * 0.8]), Spacer(1, 4)]

    out += [P("Paired t-tests, estimate E against measurement M (t &gt; 0: E larger)", "h3")]
    rows = [["Shots", "Axis", "n", "Mean E (cm)", "Mean M (cm)", "t", "df", "p"]]
    for t in v.paired:
        if t.label == "all" and not many_targets:
            continue
        rows.append([_cap(t.label), t.axis.upper(), str(t.n),
                     mean_sd(t.mean_estimated_m, t.sd_estimated_m),
                     mean_sd(t.mean_measured_m, t.sd_measured_m), fmt_t(t.t),
                     str(t.df) if math.isfinite(t.t) else DASH, fmt_p(t.p)])
    out += [simple_table(rows, [w * 0.9, w * 0.6, w * 0.6, w * 1.6, w * 1.6, w * 0.9, w * 0.7,
                                w * 1.1]), Spacer(1, 4)]

    handedness = list(study_handedness or v.handedness)
    whose = ((markup(pool_text) if pool_text else "all study participants") if study_handedness
             else "this player's shots")
    method = handedness[0].method if handedness else "Welch's t-test"
    out += [P(f"Handedness: model error D of left- against right-handed shooters ({whose})", "h3")]
    if not any(h.n_left and h.n_right for h in handedness):
        out.append(P("Needs measured shots of both left- and right-handed shooters; the staff "
                     "report of a study with both compares them here.", "small"))
    else:
        why = ("(unequal variances, Welch\u2013Satterthwaite degrees of freedom): groups of very "
               "different size and spread are the rule here." if method.startswith("Welch")
               else "(pooled variance, as in the thesis).")
        out.append(P(f"{method} {why}", "small"))
        rows = [["Axis", "Left n", "Left D (cm)", "Right n", "Right D (cm)", "t", "df", "p"]]
        for h in handedness:
            rows.append([h.axis.upper(), str(h.n_left), mean_sd(h.mean_left_m, h.sd_left_m),
                         str(h.n_right), mean_sd(h.mean_right_m, h.sd_right_m), fmt_t(h.t),
                         fmt(h.df, 1), fmt_p(h.p)])
        out += [simple_table(rows, [w * 0.6, w * 0.7, w * 1.6, w * 0.7, w * 1.6, w * 0.9,
                                    w * 0.7, w * 1.2])]
    out += [Spacer(1, 2), P("Values are mean \u00b1 SD.", "small")]
    out = _keep_subsections(out)

    plots = [b for b in ordered if b.label != "all" or not many_targets]
    plots = [b for b in plots if b.n >= 3] if many_targets else [b for b in ordered if b.n >= 3]
    cw = width / 2
    nrows = math.ceil(len(plots) / 2)
    ch = min(300.0, (frame_h - 70) / max(min(nrows, 2), 1) - 6)
    # The heading goes to the next page unless its intro and the first row of plots fit under it.
    out += [CondPageBreak(ch + 75.0), P("Bland\u2013Altman plots", "h2")]
    if not plots:
        out.append(P("The plots need at least three measured shots per target.", "small"))
        return out
    hands = {h for b in plots for h in b.hands}
    mark = (" Purple circles: left-handed shooters, green squares: right-handed; the short solid "
            "lines at the left give each hand's mean D." if {"L", "R"} <= hands else "")
    out += [P("Model error D against measured position M. Solid line: bias (mean D); dashed: "
              "95 % limits of agreement (bias \u00b1 1.96 SD); dotted green: proportional-bias "
              f"regression.{mark}", "small"), Spacer(1, 3)]
    cells = [bland_altman_chart(b, f"{_cap(b.label)} shots {DASH} {b.axis.upper()} direction",
                                cw - 6, ch) for b in plots]
    grid = [cells[i:i + 2] + [""] * (2 - len(cells[i:i + 2])) for i in range(0, len(cells), 2)]
    t = Table(grid, colWidths=[cw, cw])
    t.setStyle(_layout(3.0))
    out.append(t)
    return out


def per_model_section(points: Sequence[ShotPoint], width: float) -> list:
    """A mixed model's validation split per model: MAE and bias of each model's measured shots."""
    from puckapp.analysis.validation import bland_altman, mae_table

    measured = [p for p in points if p.has_measurement]
    models = list(dict.fromkeys(p.model for p in measured))
    if len(models) < 2:
        return []
    rows = [["Model", "Shot type", "Target", "n", "MAE total (cm)", "Bias X (cm)", "Bias Z (cm)"]]
    for i, m in enumerate(models, 1):
        sel = [p for p in measured if p.model == m]
        for c in mae_table(sel):
            g = [p for p in sel if p.shot_type == c.shot_type and p.target == c.target]
            rows.append([f"Model {i}", _cap(c.shot_type), c.target.capitalize(), str(c.n), cm(c.mae_total_m),
                         cm(bland_altman(g, "x").bias_m), cm(bland_altman(g, "z").bias_m)])
    w = width / 7
    keys = [P(f"<b>Model {i}:</b> {_model_markup(m)}", "small") for i, m in enumerate(models, 1)]
    return [KeepTogether([P("Validation per model (the shots were computed with different models)", "h3"),
                          *keys, simple_table(rows, [w * 0.9, w, w, w * 0.6, w * 1.2, w * 1.1, w * 1.1]),
                          Spacer(1, 4)])]


def _keep_subsections(flowables: list) -> list:
    """Each h3 heading kept on one page with what follows it, up to the next h3."""
    out: list = []
    group: list | None = None
    for f in flowables:
        if isinstance(f, Paragraph) and f.style.name == "h3":
            if group:
                out.append(KeepTogether(group))
            group = [f]
        elif group is not None:
            group.append(f)
        else:
            out.append(f)
    if group:
        out.append(KeepTogether(group))
    return out


def measured_section(data: ReportData, width: float, frame_h: float) -> list:
    """Thesis Fig. 6: the model's estimate E and the measured position M of each shot, per target."""
    targets = [t for t in data.resolved_targets()
               if any(p.target == t.name and p.has_measurement for p in data.points)]
    if not targets:
        return []
    same = " Both faces at the same scale." if len(targets) > 1 else ""
    head = [P("Model and measurement on the target face", "h2"),
            P("Each shot's model estimate E (filled symbol) joined by a dotted line to the "
              "position M the cameras measured on the same plane (open circle), as in the "
              f"thesis's Fig. 6.{same}", "small"), Spacer(1, 3)]
    face_h = (frame_h - 150) / min(len(targets), 2)
    return [KeepTogether(head + faces_block(data.points, targets, width, face_h, measured=True,
                                            per_row=1))]


def no_shots_section(data: ReportData) -> list:
    """Zero analysed shots: say so, count the excluded shots and give their reasons."""
    n = len(data.excluded)
    if n:
        reasons = Counter(_short_reason(e) for e in data.excluded)
        why = "; ".join(f"{plural(k, 'shot')}: {markup(r)}" for r, k in reasons.most_common())
        text = (f"None of the {plural(n, 'recorded shot')} could be analysed, so there are no "
                f"accuracy figures yet. {why}. The list below gives each file and the full reason; "
                "re-record or re-import those shots to include them.")
    else:
        text = "No shots are recorded for this choice yet."
    return [P("No analysed shots", "h2"), P(text, "body"), Spacer(1, 6)]


# ----------------------------------------------------------------------------- document

class _NumberedCanvas(Canvas):
    """A canvas that knows the page count when it draws each page's footer ("Page 2 of 3")."""

    footer: tuple[str, float, float, float] = ("", 0.0, 0.0, 0.0)  # text, x0, x1, y

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._pages: list[dict] = []

    def showPage(self) -> None:  # noqa: N802 (ReportLab's name)
        self._pages.append(dict(self.__dict__))
        self._startPage()

    def save(self) -> None:
        total = len(self._pages)
        for state in self._pages:
            self.__dict__.update(state)
            self._draw_footer(total)
            super().showPage()
        super().save()

    def _draw_footer(self, total: int) -> None:
        text, x0, x1, y = self.footer
        page = f"puckapp {__version__} {DASH} Page {self._pageNumber} of {total}"
        self.saveState()
        self.setFillColor(colors.HexColor("#666666"))
        self.setStrokeColor(colors.HexColor("#c8ced6"))
        self.setLineWidth(0.5)
        self.line(x0, y + 10, x1, y + 10)
        self.setFont(FONT, 7.5)
        self.drawRightString(x1, y, page)
        room = x1 - x0 - self.stringWidth(page, FONT, 7.5) - 18
        draw_text(self, x0, y, ellipsize(text, 7.5, room), 7.5)
        self.restoreState()


def write_report(data: ReportData, out_path: str | Path, *, compress: bool = True) -> Path:
    """Write the player's (or, with data.staff, the staff) report PDF and return its path.

    compress=False leaves page content streams readable. Raises PuckappError when the file cannot
    be written or a shot has no finite position.
    """
    register_fonts()
    path = Path(out_path)
    size = {"a4": A4, "letter": letter}.get(data.page_size.lower())
    if size is None:
        raise PuckappError(f"{path}: unknown page size {data.page_size!r} (use A4 or letter)")
    for i, p in enumerate(list(data.points) + list(data.study_points or ())
                          + list(data.history or ())):
        if not (math.isfinite(p.x_m) and math.isfinite(p.z_m)):
            who = f"player {p.player!r} " if p.player else ""
            raise PuckappError(f"{path}: shot {i + 1} of {who}has no finite impact position "
                               f"(x={p.x_m}, z={p.z_m})")
    width = size[0] - 2 * MARGIN_X - 12                   # minus the frame's 6 pt padding
    frame_h = size[1] - MARGIN_TOP - MARGIN_BOTTOM - 12

    story: list = header_section(data, width)
    if not data.points:
        story += no_shots_section(data)
        story += excluded_section(data, width)[1:] if data.excluded else []
    else:
        story += headline_section(data, width)
        story += faces_section(data, width, min(230.0, frame_h * 0.31))
        story += [KeepTogether([P("Where the misses went", "h2"),
                                quadrant_table(data.points, data.resolved_targets(), width)])]
        story += [KeepTogether([P("By shot type and target", "h2"),
                                metrics_table(data.points, data.resolved_targets(), width)])]
        story += coach_sections(data, width)
        story += [KeepTogether(trend_section(data, width))]
        story += type_progress_section(data, width)
        if data.study_points and len({p.player for p in data.study_points}) > 1:
            story += [KeepTogether(study_section(data, width))]
        if not data.staff:
            story += per_shot_section(data, width)
        story += [KeepTogether(definitions_section())]
        if data.staff:
            story += _staff_story(data, width, frame_h)

    scope = data.scope or date_span(data.resolved_sessions())
    kind = "staff report" if data.staff else "player report"
    return build_pdf(path, story, size, f"{data.title} ({kind}) {DASH} {data.player} {DASH} {scope}",
                     title=f"{data.title}: {data.player}", subject=f"Shot accuracy of {data.player}",
                     keywords=data.keywords, compress=compress)


MARGIN_X, MARGIN_TOP, MARGIN_BOTTOM = 16 * mm, 13 * mm, 16 * mm


def build_pdf(path: Path, story: list, size: tuple[float, float], footer_text: str, *, title: str,
              subject: str, keywords: str, compress: bool = True) -> Path:
    """Lay the story out on numbered pages with the report's margins, footer and embedded font."""
    class Numbered(_NumberedCanvas):
        footer = (footer_text, MARGIN_X, size[0] - MARGIN_X, 8 * mm)

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        doc = SimpleDocTemplate(
            str(path), pagesize=size, leftMargin=MARGIN_X, rightMargin=MARGIN_X,
            topMargin=MARGIN_TOP, bottomMargin=MARGIN_BOTTOM, title=title, author="puckapp", subject=subject,
            keywords=keywords, creator=f"puckapp {__version__}", pageCompression=1 if compress else 0, invariant=1,
            initialFontName=FONT)   # no stray, non-embedded Helvetica on any page
        doc.build(story, canvasmaker=Numbered)
    except OSError as e:
        raise PuckappError(f"{path}: cannot write report: {e.strerror or e}") from e
    return path


def uncertainty_section(data: ReportData, width: float) -> list:
    """Each group's scatter beside its shots' own 1 sigma (is the spread the shooting or the cameras?)."""
    from puckapp.analysis.spread import dispersion_table

    out: list = [P("Per-shot uncertainty beside the group's dispersion", "h2")]
    rows_d = dispersion_table(data.points)
    if not any(r.n_sigma for r in rows_d):
        return out + [P("No shot of this report carries a per-shot uncertainty (shots imported before "
                        "puckapp computed it); import them again to add it.", "small")]
    out.append(P("SD: how far the group's shots scatter. σ: each shot's own 1σ uncertainty, "
                 "from the capture's marker noise (the rigid-body fit residual) carried through the "
                 "launch fit and the flight; the median of the group's shots, and the largest. "
                 "It does not include the model's own error (see the validation below). From σ: "
                 "the part of the group's variance that the measurement alone would explain.",
                 "small"))
    rows = [["Shot type", "Target", "n", "SD x (cm)", "SD z (cm)", "Median σx (cm)",
             "Median σz (cm)", "Largest σ (cm)", "From σ"]]
    for r in rows_d:
        share = r.measurement_share_pct
        rows.append([_cap(r.shot_type) if r.shot_type != "all" else "All shots",
                     r.target.capitalize() if r.target != "all" else "", str(r.n),
                     fmt(r.sd_x_cm, 1), fmt(r.sd_z_cm, 1), fmt(r.sigma_x_cm, 2), fmt(r.sigma_z_cm, 2),
                     fmt(r.sigma_max_cm, 2),
                     DASH if not math.isfinite(share) else ("< 0.1 %" if share < 0.05 else f"{fmt(share, 1)} %")])
    w = width / 9
    out.append(simple_table(rows, [w * 1.05, w * 0.9, w * 0.5, w * 0.95, w * 0.95, w * 1.15, w * 1.15,
                                   w * 1.1, w * 1.25]))
    return [KeepTogether(out)]


def error_sigma_section(data: ReportData, width: float) -> list:
    """The model error D of the measured shots against each shot's own 1 sigma: chart and numbers."""
    from puckapp.analysis.spread import normalised_errors
    from puckapp.report.charts import error_ellipse_chart, error_ellipse_legend

    ne = normalised_errors(data.points)
    if ne.n < 2:
        return []
    rms = max(ne.rms_x, ne.rms_z)
    calibrated = data.model.startswith("calibrated")
    worst = (f" The RMS of D/σ is {fmt(rms, 1)} on the worse axis; the largest single shot's D is "
             f"{fmt(ne.max_ratio, 1)} times its σ.")
    if rms > 1.4 and calibrated:
        verdict = ("With a calibrated model profile, D is still well above what the launch's noise "
                   f"alone explains.{worst} What is left is the model's shape (its coefficient curves), "
                   "the noise of M itself and the odd shot the capture saw badly.")
    elif rms > 1.4:
        verdict = (f"The model's own error dominates over the capture's noise.{worst} A calibration to "
                   "this facility's shots (puckapp calibrate, then the session's model profile) removes "
                   "the part that is a bias.")
    elif rms >= 0.7:
        verdict = ("The model error is at the level of the capture's noise: the model explains these "
                   f"shots about as well as the cameras allow.{worst}")
    else:
        verdict = "The model error is below the stated uncertainty: σ is on the safe side here."
    split = ""
    if {"L", "R"} <= set(ne.hands):   # the two hands' errors sit apart: say each one's
        parts = []
        for hand, word in (("L", "left"), ("R", "right")):
            dx = [v for v, h in zip(ne.d_x_cm, ne.hands) if h == hand]
            dz = [v for v, h in zip(ne.d_z_cm, ne.hands) if h == hand]
            parts.append(f"{word}-handed shooters ({len(dx)}) mean D {fmt(sum(dx) / len(dx), 2)} cm "
                         f"left–right, {fmt(sum(dz) / len(dz), 2)} cm up–down")
        split = " By hand: " + "; ".join(parts) + " (the Bland–Altman plots mark them)."
    text = (f"For {plural(ne.n, 'measured shot')}: RMS of D/σ {fmt(ne.rms_x, 2)} left–right "
            f"and {fmt(ne.rms_z, 2)} up–down; {fmt(ne.within_1sigma_pct, 0)} % of the shots lie within "
            f"their 1σ ellipse and {fmt(ne.within_2sigma_pct, 0)} % within 2σ (about 1, 39 % and "
            f"86 % if the model had no error of its own). {verdict}{split}")
    side = min(width * 0.55, 250.0)
    chart = error_ellipse_chart(ne, side, side)
    body = Table([[chart, [P(text, "small"), Spacer(1, 4), error_ellipse_legend(ne, width - side - 12)]]],
                 colWidths=[side + 12, width - side - 12])
    body.setStyle(_layout(0.0, ("VALIGN", (0, 0), (-1, -1), "TOP")))
    return [KeepTogether([P("Model error against per-shot uncertainty", "h2"),
                          P("Each measured shot's error D = E − M with its own 1σ ellipse around "
                            "it. Where an ellipse covers the centre, that shot's model error is within "
                            "what the capture's noise explains.", "small"), Spacer(1, 3), body])]


def _staff_story(data: ReportData, width: float, frame_h: float) -> list:
    out: list = [PageBreak(), P("Staff pages: exclusions, study data, model validation", "h1"),
                 Spacer(1, 2)]
    if data.model:
        out.append(P(f"<b>Model:</b> {_model_markup(data.model)}", "small"))
    out += excluded_section(data, width)
    out += per_shot_section(data, width, every=True)
    out += uncertainty_section(data, width)
    return out + validation_story(data, width, frame_h)


def validation_story(data: ReportData, width: float, frame_h: float, what: str = "report") -> list:
    """Model validation of data.points (Tables 3-4, paired t), with the handedness test over
    data.study_points, then Fig. 6 and D against sigma; or a line saying nothing was measured."""
    v = validate(data.points)
    if not v.n:
        return [P("Model validation", "h2"),
                P(f"No shot of this {what} has a measured position on the target plane, so the "
                  "model cannot be checked against the cameras here.", "small")]
    study_v = (v if data.study_points is data.points else validate(data.study_points)) if data.study_points else None
    hand = study_v.handedness if study_v is not None and study_v.n else ()
    if hand and not any(h.n_left and h.n_right for h in hand):
        hand = ()
    return [CondPageBreak(frame_h * 0.45), *validation_section(v, width, frame_h, hand, data.pool_text),
            *per_model_section(data.points, width),
            *measured_section(data, width, frame_h), *error_sigma_section(data, width)]
