"""The Shot Accuracy Report PDF (thesis Appendix B), laid out with ReportLab Platypus.

Pages: 1 summary (header, metrics table, definitions, quadrant breakdown); 2 shot accuracy chart(s);
then, when there is data for them, study averages and per-session trends; model validation
(Tables 3-4, t-tests) and Bland-Altman plots.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from datetime import date
from pathlib import Path
from xml.sax.saxutils import escape

from reportlab.lib import colors
from reportlab.lib.enums import TA_CENTER, TA_LEFT
from reportlab.lib.pagesizes import A4, letter
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.platypus import (
    CondPageBreak, KeepTogether, PageBreak, Paragraph, SimpleDocTemplate, Spacer, Table, TableStyle,
)

from puckapp.analysis.accuracy import (
    QUADRANT_KEYS, SHOT_TYPE_ORDER, AccuracyCell, SessionAccuracy, ShotPoint, accuracy_table,
    study_average_table, order_names, quadrant_breakdown, session_accuracy,
)
from puckapp.analysis.validation import HandednessTest, ValidationSummary, validate
from puckapp.errors import PuckappError
from puckapp.report.charts import FONT, FONT_BOLD, bland_altman_chart, shot_chart, trend_chart
from puckapp.report.model import ReportData

DASH = "\u2013"
HEAD_BG = colors.HexColor("#dfe7f1")
SUB_BG = colors.HexColor("#eef2f7")
RULE = colors.HexColor("#9aa5b1")

STYLE = {
    "title": ParagraphStyle("title", fontName=FONT_BOLD, fontSize=18, leading=22, spaceAfter=6),
    "h2": ParagraphStyle("h2", fontName=FONT_BOLD, fontSize=13, leading=16, spaceBefore=8,
                         spaceAfter=5),
    "body": ParagraphStyle("body", fontName=FONT, fontSize=10, leading=13),
    "small": ParagraphStyle("small", fontName=FONT, fontSize=8.8, leading=11.5, spaceAfter=2.5,
                            alignment=TA_LEFT),
    "cell": ParagraphStyle("cell", fontName=FONT, fontSize=9.5, leading=11.5),
    "cellb": ParagraphStyle("cellb", fontName=FONT_BOLD, fontSize=9.5, leading=11.5),
}

METRIC_ROWS: tuple[tuple[str, str, int], ...] = (
    ("Mean Left-Right Distance (cm)", "mean_lr_cm", 1),
    ("Mean Vertical Distance (cm)", "mean_vertical_cm", 1),
    ("Mean Radial Distance (cm)", "mean_radial_cm", 1),
    ("Grouping Size (cm)", "grouping_cm", 1),
    ("Mean Shot Velocity (m/s)", "mean_speed_mps", 1),
    ("On Target (%)", "on_target_pct", 0),
    ("Shots (n)", "n", 0),
)
QUADRANT_LABELS = {"on_target": "On Target", "top_left": "Top Left", "top_right": "Top Right",
                   "bottom_left": "Bottom Left", "bottom_right": "Bottom Right"}

DEFINITIONS: tuple[tuple[str, str], ...] = (
    ("Mean Left-Right Distance", "Average horizontal distance from the center of the target "
     "(negative numbers are left of the target, positive numbers are right of the target)."),
    ("Mean Vertical Distance", "Average vertical distance from the center of the target "
     "(negative numbers are below the target, positive numbers are above the target)."),
    ("Mean Radial Distance", "Average total distance from the center of the target."),
    ("Grouping Size", "Diameter of the smallest circle that contains all shots "
     "(0 for a single shot)."),
    ("Mean Shot Velocity", "Average puck speed at release."),
    ("On Target", "Share of shots whose distance from the center is no more than the target "
     "radius (edge counts as on target)."),
    ("Quadrants", "Shots that miss the target are counted by where they pass relative to its "
     "center, as seen by the shooter; a miss exactly level with the center counts as top, exactly "
     "in line with it as right. On-target shots count only as On Target."),
)


# ----------------------------------------------------------------------------- formatting

def fmt(v: float | int | None, nd: int = 1) -> str:
    """A number for a table cell; en dash for missing values."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return DASH
    return f"{v:.{nd}f}"


def fmt_p(p: float) -> str:
    if not math.isfinite(p):
        return DASH
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def nice_date(s: str) -> str:
    try:
        d = date.fromisoformat(s[:10])
    except (ValueError, TypeError):
        return s
    return f"{d.strftime('%b')} {d.day}, {d.year}"


def date_text(sessions: Sequence[str]) -> str:
    if not sessions:
        return DASH
    if len(sessions) == 1:
        return nice_date(sessions[0])
    ordered = sorted(sessions)
    return f"{nice_date(ordered[0])} {DASH} {nice_date(ordered[-1])} ({len(sessions)} sessions)"


def hand_text(h: str) -> str:
    return {"L": "Left", "R": "Right"}.get(h.upper(), h or DASH)


def P(text: str, style: str = "body") -> Paragraph:
    return Paragraph(text, STYLE[style])


# ----------------------------------------------------------------------------- tables

def grid_columns(data: ReportData, points: Sequence[ShotPoint]) -> list[tuple[str, str]]:
    """Table columns: shot types (wrist, slap always) x targets (the report's, else near/far)."""
    types = order_names(list(SHOT_TYPE_ORDER) + [p.shot_type for p in points], SHOT_TYPE_ORDER)
    targets = [t.name for t in data.resolved_targets()] or ["near", "far"]
    return [(st, tg) for st in types for tg in targets]


def _table_style(header_rows: int, ncols: int, nrows: int) -> TableStyle:
    cmds = [
        ("FONT", (0, 0), (-1, -1), FONT, 9.5),
        ("FONT", (0, 0), (-1, header_rows - 1), FONT_BOLD, 9.5),
        ("BACKGROUND", (0, 0), (-1, header_rows - 1), HEAD_BG),
        ("ALIGN", (1, 0), (-1, -1), "CENTER"),
        ("VALIGN", (0, 0), (-1, -1), "MIDDLE"),
        ("LINEBELOW", (0, header_rows - 1), (-1, header_rows - 1), 0.8, RULE),
        ("BOX", (0, 0), (-1, -1), 0.8, RULE),
        ("INNERGRID", (0, header_rows), (-1, -1), 0.25, colors.HexColor("#d0d6dd")),
        ("TOPPADDING", (0, 0), (-1, -1), 3.5),
        ("BOTTOMPADDING", (0, 0), (-1, -1), 3.5),
    ]
    for r in range(header_rows, nrows):
        if (r - header_rows) % 2 == 1:
            cmds.append(("BACKGROUND", (0, r), (-1, r), colors.HexColor("#f6f8fa")))
    return TableStyle(cmds)


def metrics_table(cells: Sequence[AccuracyCell], columns: Sequence[tuple[str, str]],
                  width: float) -> Table:
    """Appendix B's table: metric rows, shot type x target columns; en dash for empty cells."""
    by_key = {(c.shot_type, c.target): c for c in cells}
    types = list(dict.fromkeys(st for st, _ in columns))
    head1 = [""]
    head2 = [""]
    spans = []
    for st in types:
        tgs = [tg for s, tg in columns if s == st]
        start = len(head1)
        head1 += [st.capitalize()] + [""] * (len(tgs) - 1)
        head2 += [tg.capitalize() for tg in tgs]
        spans.append(("SPAN", (start, 0), (start + len(tgs) - 1, 0)))
    rows = [head1, head2]
    for label, attr, nd in METRIC_ROWS:
        row = [label]
        for key in columns:
            c = by_key.get(key)
            row.append(fmt(getattr(c, attr), nd) if c is not None and c.n else
                       ("0" if attr == "n" else DASH))
        rows.append(row)
    label_w = min(200.0, width * 0.42)
    col_w = (width - label_w) / max(len(columns), 1)
    t = Table(rows, colWidths=[label_w] + [col_w] * len(columns), repeatRows=2)
    style = _table_style(2, len(columns) + 1, len(rows))
    for s in spans:
        style.add(*s)
    for i in range(1, len(types)):
        col = 1 + sum(1 for s, _ in columns if s in types[:i])
        style.add("LINEBEFORE", (col, 0), (col, -1), 0.8, RULE)
    t.setStyle(style)
    return t


def quadrant_table(points: Sequence[ShotPoint], columns: Sequence[tuple[str, str]],
                   width: float) -> Table:
    """% of shots (and counts) per quadrant for each column and for all of the player's shots."""
    head = ["% of shots (count)"] + [f"{st.capitalize()} {tg}" for st, tg in columns] + ["All shots"]
    groups = [[p for p in points if (p.shot_type, p.target) == key] for key in columns]
    groups.append(list(points))
    qs = [quadrant_breakdown(g) for g in groups]
    rows = [head]
    for k in QUADRANT_KEYS:
        row = [QUADRANT_LABELS[k]]
        for g, q in zip(groups, qs):
            row.append(DASH if not g else f"{q[k]:.0f}% ({round(q[k] * len(g) / 100)})")
        rows.append(row)
    label_w = min(130.0, width * 0.26)
    col_w = (width - label_w) / (len(columns) + 1)
    t = Table(rows, colWidths=[label_w] + [col_w] * (len(columns) + 1))
    style = _table_style(1, len(head), len(rows))
    style.add("FONT", (-1, 1), (-1, -1), FONT_BOLD, 9.5)
    style.add("LINEBEFORE", (-1, 0), (-1, -1), 0.8, RULE)
    style.add("FONT", (0, 0), (-1, 0), FONT_BOLD, 8.5)
    t.setStyle(style)
    return t


def simple_table(rows: list[list[str]], col_widths: Sequence[float], header_rows: int = 1,
                 font_size: float = 9.0) -> Table:
    """A numeric table whose header cells wrap instead of overflowing."""
    head_style = ParagraphStyle("th", fontName=FONT_BOLD, fontSize=font_size,
                                leading=font_size + 2, alignment=TA_CENTER)
    rows = [[Paragraph(escape(c), head_style) for c in r] for r in rows[:header_rows]] + \
        rows[header_rows:]
    t = Table(rows, colWidths=list(col_widths), repeatRows=header_rows)
    style = _table_style(header_rows, len(rows[0]), len(rows))
    style.add("FONT", (0, header_rows), (-1, -1), FONT, font_size)
    style.add("FONT", (0, 0), (-1, header_rows - 1), FONT_BOLD, font_size)
    t.setStyle(style)
    return t


# ----------------------------------------------------------------------------- sections

def summary_section(data: ReportData, width: float) -> list:
    pts = list(data.points)
    columns = grid_columns(data, pts)
    info = [
        ["Player", data.player or DASH, "Shooting hand", hand_text(data.handedness)],
        ["Date(s)", date_text(data.resolved_sessions()), "Facility", data.facility or DASH],
    ]
    if data.air_conditions:
        info.append(["Air conditions", data.air_conditions, "", ""])
    targets = data.resolved_targets()
    ttext = "; ".join(
        f"{t.name.capitalize()}: height {100 * t.height_m:.0f} cm, diameter "
        f"{100 * t.diameter_m:.0f} cm" for t in targets) or DASH
    info.append(["Targets", ttext, "", ""])
    lw, rw = 80.0, 84.0
    info_rows = [[P(f"<b>{escape(a)}</b>", "cell"), P(escape(b), "cell"),
                  P(f"<b>{escape(c)}</b>", "cell"), P(escape(d), "cell")] for a, b, c, d in info]
    info_t = Table(info_rows, colWidths=[lw, width * 0.55 - lw, rw, width * 0.45 - rw])
    st = TableStyle([("VALIGN", (0, 0), (-1, -1), "TOP"),
                     ("TOPPADDING", (0, 0), (-1, -1), 1.5), ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5),
                     ("LEFTPADDING", (0, 0), (-1, -1), 0)])
    for r, row in enumerate(info):
        if not row[2]:
            st.add("SPAN", (1, r), (3, r))
    info_t.setStyle(st)

    if targets and len({(t.height_m, t.diameter_m) for t in targets}) == 1:
        tline = (f"Target Height = {100 * targets[0].height_m:.0f} cm (center, above the ice)"
                 f"&nbsp;&nbsp;&nbsp;&nbsp;Target Diameter = {100 * targets[0].diameter_m:.0f} cm")
    else:
        tline = "Target heights and diameters as listed above."
    defs = [P(f"<b>{escape(k)}:</b> {escape(v)}", "small") for k, v in DEFINITIONS]
    return [
        P(escape(data.title), "title"),
        info_t,
        Spacer(1, 8),
        P("Accuracy by Shot Type and Target", "h2"),
        metrics_table(accuracy_table(pts), columns, width),
        Spacer(1, 4),
        P(tline, "small"),
        Spacer(1, 4),
        KeepTogether([P("Definitions", "h2"), *defs]),
        KeepTogether([P("Breakdown by Quadrant", "h2"), quadrant_table(pts, columns, width)]),
    ]


def chart_section(data: ReportData, width: float, frame_h: float) -> list:
    out: list = []
    targets = data.resolved_targets()
    per_page = 2 if len(targets) > 1 else 1
    max_h = (frame_h - 24) / per_page - 24
    for i, t in enumerate(targets):
        if i and i % per_page == 0:
            out.append(PageBreak())
        heading = "Shot Accuracy Chart" + (" (continued)" if i >= per_page and i % per_page == 0
                                           else "")
        block = []
        if i % per_page == 0:
            block.append(P(heading, "h2"))
        block.append(P(f"<b>{escape(t.name.capitalize())} target</b> {DASH} impacts as seen by the "
                       "shooter, in cm from the target center; dashed outline: virtual net on the "
                       "ice.", "small"))
        block.append(shot_chart(data.points, t, width, max_h))
        out.append(KeepTogether(block))
    return out


def study_section(data: ReportData, width: float) -> list:
    sp = list(data.study_points or ())
    players = {p.player for p in sp}
    return [
        P("Average Values for All Study Participants", "h2"),
        metrics_table(study_average_table(sp), grid_columns(data, sp), width),
        Spacer(1, 3),
        P(f"Computed over the pooled shots of all {len(players)} participant(s) "
          f"({len(sp)} shots), this player included.", "small"),
        Spacer(1, 6),
    ]


def trend_section(sessions: Sequence[SessionAccuracy], width: float, chart_h: float) -> list:
    return [
        P("Trends by Session", "h2"),
        P("Each line is one shot type and target; the thick black line is all shots of the "
          "session together.", "small"),
        trend_chart(sessions, "mean_radial_cm", "Mean radial distance (cm)", width, chart_h),
        Spacer(1, 6),
        trend_chart(sessions, "on_target_pct", "On target (%)", width, chart_h, y_ceiling=100.0),
    ]


def cm(x: float) -> str:
    """Metres as a cm table entry."""
    return fmt(100 * x, 2)


def mean_sd(mean: float, sd: float) -> str:
    """'mean ± SD' in cm; just the mean when SD is undefined, a dash when there is no mean."""
    if not math.isfinite(mean):
        return DASH
    return cm(mean) if not math.isfinite(sd) else f"{cm(mean)} \u00b1 {cm(sd)}"


def validation_section(v: ValidationSummary, width: float, frame_h: float,
                       study_handedness: Sequence[HandednessTest] = ()) -> list:
    out: list = [
        P("Model Validation", "h2"),
        P(f"For {v.n} shots the puck position M was also measured (optical motion capture, the "
          "reference) on an evaluation plane and compared with the model's estimate E at the same "
          "distance. Error D = E - M: negative values mean the model placed the puck left of / "
          "below the measured position.", "small"),
        Spacer(1, 4),
        P("<b>Mean absolute error</b> (thesis Table 3)", "body"),
        Spacer(1, 2),
    ]
    rows = [["Shot type", "Target", "n", "MAE X (cm)", "MAE Z (cm)", "MAE total (cm)",
             "Eval. distance (m)"]]
    for c in list(v.mae) + [v.mae_all]:
        rows.append([c.shot_type.capitalize() if c.shot_type != "all" else "All shots",
                     c.target.capitalize() if c.target != "all" else "", str(c.n),
                     cm(c.mae_x_m), cm(c.mae_z_m), cm(c.mae_total_m), fmt(c.mean_evaluation_y_m, 1)])
    w = width / 7
    out += [simple_table(rows, [w * 1.1, w * 0.9, w * 0.6, w, w, w * 1.2, w * 1.2]), Spacer(1, 8)]

    out += [P("<b>Bland-Altman agreement</b> (thesis Table 4, Appendix A) "
              f"{DASH} limits of agreement = bias \u00b1 1.96 SD; proportional bias c from "
              "D = bias + c (M - mean M)", "body"), Spacer(1, 2)]
    rows = [["Condition", "n", "Bias (cm)", "SD (cm)", "Lower 95% (cm)", "Upper 95% (cm)",
             "c \u00b1 SE", "p (c)"]]
    ordered = sorted(v.bland_altman, key=lambda b: (b.axis, b.label == "all"))
    for b in ordered:
        name = "All shots" if b.label == "all" else f"{b.label.capitalize()} shots"
        c_txt = DASH if not math.isfinite(b.slope) else f"{b.slope:.3f} \u00b1 {b.slope_stderr:.3f}"
        rows.append([f"{name} {DASH} {b.axis.upper()}", str(b.n), cm(b.bias_m), cm(b.sd_m),
                     cm(b.loa_lower_m), cm(b.loa_upper_m), c_txt, fmt_p(b.slope_p)])
    w = width / 8
    out += [simple_table(rows, [w * 1.6, w * 0.5, w * 0.9, w * 0.8, w * 1.1, w * 1.1, w * 1.2,
                                w * 0.8]), Spacer(1, 8)]

    out += [P("<b>Paired t-tests</b>, estimated E vs measured M (t > 0: E larger)", "body"),
            Spacer(1, 2)]
    rows = [["Shots", "Axis", "n", "Mean E (cm)", "Mean M (cm)", "t", "df", "p"]]
    for t in v.paired:
        rows.append(["All" if t.label == "all" else t.label.capitalize(), t.axis.upper(),
                     str(t.n), mean_sd(t.mean_estimated_m, t.sd_estimated_m),
                     mean_sd(t.mean_measured_m, t.sd_measured_m), fmt(t.t, 2),
                     str(t.df), fmt_p(t.p)])
    w = width / 8
    out += [simple_table(rows, [w * 0.9, w * 0.6, w * 0.6, w * 1.6, w * 1.6, w * 0.9, w * 0.7,
                                w * 1.1]), Spacer(1, 8)]

    whose = "all study participants" if study_handedness else "this player's shots"
    out += [P("<b>Handedness</b>: model error D of left- vs right-handed shooters "
              f"(independent t-test, {whose})", "body"), Spacer(1, 2)]
    rows = [["Axis", "Left n", "Left D (cm)", "Right n", "Right D (cm)", "t", "df", "p"]]
    handedness = study_handedness or v.handedness
    for h in handedness:
        rows.append([h.axis.upper(), str(h.n_left), mean_sd(h.mean_left_m, h.sd_left_m),
                     str(h.n_right), mean_sd(h.mean_right_m, h.sd_right_m),
                     fmt(h.t, 2), str(h.df), fmt_p(h.p)])
    out += [simple_table(rows, [w * 0.6, w * 0.7, w * 1.6, w * 0.7, w * 1.6, w * 0.9, w * 0.7,
                                w * 1.2]),
            Spacer(1, 3), P("Values are mean \u00b1 SD.", "small")]

    # Bland-Altman plots, two per row: X then Z, one column per target.
    plots = [b for b in ordered if b.label != "all"] or list(ordered)
    out += [PageBreak(), P("Bland-Altman Plots", "h2"),
            P("Model error D against measured position M. Solid line: bias (mean D); dashed: "
              "95% limits of agreement (bias \u00b1 1.96 SD); dotted green: proportional-bias "
              "regression.", "small"), Spacer(1, 4)]
    cw = width / 2
    nrows = math.ceil(len(plots) / 2)
    ch = min(300.0, (frame_h - 70) / max(min(nrows, 2), 1) - 6)
    cells = [bland_altman_chart(b, f"{'All' if b.label == 'all' else b.label.capitalize()} "
                                f"shots {DASH} {b.axis.upper()} direction", cw - 6, ch)
             for b in plots]
    grid = [cells[i:i + 2] + [""] * (2 - len(cells[i:i + 2])) for i in range(0, len(cells), 2)]
    t = Table(grid, colWidths=[cw, cw])
    t.setStyle(TableStyle([("LEFTPADDING", (0, 0), (-1, -1), 0), ("RIGHTPADDING", (0, 0), (-1, -1), 0),
                           ("TOPPADDING", (0, 0), (-1, -1), 3), ("BOTTOMPADDING", (0, 0), (-1, -1), 3)]))
    out.append(t)
    return out


def measured_section(data: ReportData, width: float, frame_h: float) -> list:
    """Thesis Fig. 6: the model's estimate E and the measured position M of each shot, per target."""
    targets = [t for t in data.resolved_targets()
               if any(p.target == t.name and p.has_measurement for p in data.points)]
    if not targets:
        return []
    out: list = [PageBreak(), P("Model and Measurement on the Target Face", "h2"),
                 P("Each shot's model estimate E (filled symbol) joined by a dotted line to the "
                   "position M the cameras measured on the same plane (open circle), as in the "
                   "thesis's Fig. 6.", "small"), Spacer(1, 4)]
    h = (frame_h - 60) / min(len(targets), 2) - 20
    for t in targets:
        out += [P(f"<b>{t.name.capitalize()} target</b>", "body"),
                shot_chart(data.points, t, width, h, measured=True), Spacer(1, 6)]
    return out


# ----------------------------------------------------------------------------- document

def _sessions_for_trend(data: ReportData) -> list[SessionAccuracy]:
    """Sessions for the trend page, oldest first, with ISO dates shown as "Jan 18, 2019"."""
    if data.session_accuracy is not None:
        ses = sorted(data.session_accuracy, key=lambda s: (s.date, s.label))
    elif len({p.session_date for p in data.points if p.session_date}) >= 2:
        ses = session_accuracy(p for p in data.points if p.session_date)
    else:
        return []
    return [replace(s, label=nice_date(s.label)) for s in ses]


def write_report(data: ReportData, out_path: str | Path, *, compress: bool = True) -> Path:
    """Write the player's Shot Accuracy Report PDF and return its path.

    compress=False leaves page content streams readable (used by tests to find the text).
    Raises PuckappError when the file cannot be written.
    """
    path = Path(out_path)
    size = {"a4": A4, "letter": letter}.get(data.page_size.lower())
    if size is None:
        raise PuckappError(f"{path}: unknown page size {data.page_size!r} (use A4 or letter)")
    for i, p in enumerate(list(data.points) + list(data.study_points or ())):
        if not (math.isfinite(p.x_m) and math.isfinite(p.z_m)):
            who = f"player {p.player!r} " if p.player else ""
            raise PuckappError(f"{path}: shot {i + 1} of {who}has no finite impact position "
                               f"(x={p.x_m}, z={p.z_m})")
    margin_x, margin_top, margin_bottom = 18 * mm, 15 * mm, 17 * mm
    width = size[0] - 2 * margin_x - 12                   # minus the frame's 6 pt padding
    frame_h = size[1] - margin_top - margin_bottom - 12

    story: list = summary_section(data, width)
    story += [PageBreak(), *chart_section(data, width, frame_h)]

    sessions = _sessions_for_trend(data)
    has_study = bool(data.study_points)
    if has_study or len(sessions) >= 2:
        story.append(PageBreak())
        if has_study:
            story += study_section(data, width)
        if len(sessions) >= 2:
            chart_h = 200.0 if has_study else 300.0
            story += [CondPageBreak(2 * chart_h + 40), *trend_section(sessions, width, chart_h)]

    v = validate(data.points)
    if v.n:
        study_v = validate(data.study_points) if data.study_points else None
        hand = study_v.handedness if study_v is not None and study_v.n else ()
        if hand and not any(h.n_left and h.n_right for h in hand):
            hand = ()
        story += [PageBreak(), *validation_section(v, width, frame_h, hand)]
        story += measured_section(data, width, frame_h)

    footer_text = f"{data.title} {DASH} {data.player}"

    def on_page(canvas, doc) -> None:
        canvas.saveState()
        canvas.setFont(FONT, 8)
        canvas.setFillColor(colors.HexColor("#666666"))
        canvas.drawString(margin_x, 9 * mm, footer_text)
        canvas.drawRightString(size[0] - margin_x, 9 * mm, f"Page {doc.page}")
        canvas.restoreState()

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        doc = SimpleDocTemplate(
            str(path), pagesize=size, leftMargin=margin_x, rightMargin=margin_x,
            topMargin=margin_top, bottomMargin=margin_bottom, title=data.title,
            author="puckapp", subject=f"Shot accuracy of {data.player}",
            pageCompression=1 if compress else 0, invariant=1)
        doc.build(story, onFirstPage=on_page, onLaterPages=on_page)
    except OSError as e:
        raise PuckappError(f"{path}: cannot write report: {e.strerror or e}") from e
    return path
