"""The session summary (a staff report of one session, every player on it): who shot how well, the
pooled faces and tables, the shots left out and why, and the model validation over all the
session's measured shots, so that staff read a whole training day in one document."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from reportlab.lib.pagesizes import A4, letter
from reportlab.platypus import CondPageBreak, KeepTogether, Spacer, Table

from puckapp.analysis.accuracy import ShotPoint
from puckapp.errors import PuckappError
from puckapp.report.model import ReportData
from puckapp.report.pdf import (
    BAND, MARGIN_BOTTOM, MARGIN_TOP, MARGIN_X, P, _kv_table, _layout, _model_markup, _targets_text, build_pdf,
    faces_section, metrics_table, quadrant_table, simple_table, uncertainty_section, validation_story,
)
from puckapp.report.text import DASH, fmt, hand_text, markup, plural, register_fonts, wrap_path


@dataclass(frozen=True)
class PlayerRow:
    """One player's line in the session summary: counts and the pooled accuracy over their shots."""

    name: str
    hand: str
    n_ok: int
    n_excluded: int
    on_target_pct: float
    mean_radial_cm: float
    rms_radial_cm: float
    sd_lr_cm: float
    sd_vertical_cm: float
    mean_speed_mps: float


def _sd(values: Sequence[float]) -> float:
    n = len(values)
    if n < 2:
        return math.nan
    m = sum(values) / n
    return math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))


def player_row(name: str, hand: str, points: Sequence[ShotPoint], n_excluded: int) -> PlayerRow:
    """The summary line of one player's analysed shots (positions from each shot's target centre)."""
    n = len(points)
    if not n:
        return PlayerRow(name, hand, 0, n_excluded, *(math.nan,) * 6)
    r = [100.0 * p.radial_m for p in points]
    speeds = [p.speed_mps for p in points if math.isfinite(p.speed_mps)]
    return PlayerRow(name, hand, n, n_excluded, 100.0 * sum(p.on_target for p in points) / n, sum(r) / n,
                     math.sqrt(sum(v * v for v in r) / n), _sd([100.0 * p.x_m for p in points]),
                     _sd([100.0 * p.z_m for p in points]), sum(speeds) / len(speeds) if speeds else math.nan)


def players_section(rows: Sequence[PlayerRow], width: float) -> list:
    table = [["Player", "Hand", "Shots", "Left out", "On target", "Mean r (cm)", "RMS r (cm)", "SD x (cm)",
              "SD z (cm)", "Speed (m/s)"]]
    for r in rows:
        table.append([r.name, hand_text(r.hand).lower() if r.hand else DASH, str(r.n_ok), str(r.n_excluded),
                      f"{fmt(r.on_target_pct, 0)} %" if math.isfinite(r.on_target_pct) else DASH,
                      fmt(r.mean_radial_cm, 1), fmt(r.rms_radial_cm, 1), fmt(r.sd_lr_cm, 1),
                      fmt(r.sd_vertical_cm, 1), fmt(r.mean_speed_mps, 1)])
    w = width / 10
    return [KeepTogether([
        P("Players", "h2"),
        P("Each player's analysed shots of this session, all shot types and targets pooled. Shots: "
          "analysed; left out: excluded or not analysable (listed with the reasons below). r: the distance of "
          "the impact from the target centre, its mean and RMS; SD x and z: the scatter (n − 1) "
          "left–right and up–down; speed: the mean launch speed. Each player's own report breaks these "
          "down by shot type and target.", "small"),
        simple_table(table, [w * 1.9, w * 0.8, w * 0.8, w * 0.8, w * 0.9, w * 0.95, w * 0.95, w * 0.95,
                             w * 0.95, w * 1.0], wrap=True)])]


def excluded_rows_section(rows: Sequence[tuple[str, str, str, str, str, str]], width: float) -> list:
    out: list = [P("Shots not in the numbers", "h2")]
    if not rows:
        return out + [P("Every recorded shot of this session was analysed.", "small")]
    w = width
    table = [["Player", "File (shot id)", "Type", "Target", "Status", "Reason"],
             *[[r[0], P(wrap_path(r[1], 8.6, w * 0.17 - 12), "cell"), *r[2:]] for r in rows]]
    out.append(simple_table(table, [w * 0.17, w * 0.17, w * 0.08, w * 0.09, w * 0.11, w * 0.38], wrap=True))
    return out


def write_session_pdf(data: ReportData, rows: Sequence[PlayerRow],
                      excluded: Sequence[tuple[str, str, str, str, str, str]], out_path: str | Path,
                      *, session_line: str, n_players: int) -> Path:
    """Write the session summary PDF. data.points are every player's analysed shots of the session."""
    register_fonts()
    path = Path(out_path)
    size = {"a4": A4, "letter": letter}.get(data.page_size.lower())
    if size is None:
        raise PuckappError(f"{path}: unknown page size {data.page_size!r} (use A4 or letter)")
    width = size[0] - 2 * MARGIN_X - 12                   # minus the frame's 6 pt padding
    frame_h = size[1] - MARGIN_TOP - MARGIN_BOTTOM - 12

    band = Table([[P(markup(data.title), "title"), P("Staff report", "kind")]], colWidths=[width * 0.7, width * 0.3])
    band.setStyle(_layout(0.0, ("VALIGN", (0, 0), (-1, -1), "BOTTOM"), ("LINEBELOW", (0, 0), (-1, 0), 1.4, BAND),
                          ("BOTTOMPADDING", (0, 0), (-1, -1), 4)))
    kv = [("Session", markup(session_line)), ("Facility", markup(data.facility) if data.facility else DASH)]
    if data.air_conditions:
        kv.append(("Conditions", "<br/>".join(markup(a) for a in data.air_conditions)))
    kv += [("Targets", _targets_text(data.resolved_targets())),
           ("Players", plural(n_players, "player")),
           ("Shots", f"{plural(len(data.points), 'analysed shot')}"
                     + (f", {len(excluded)} not analysed (listed below)" if excluded else "")),
           ("Model", _model_markup(data.model) if data.model else "puckapp 6-DOF flight model")]
    story: list = [band, Spacer(1, 5), _kv_table(kv, width), Spacer(1, 6)]
    story += players_section(rows, width)
    if data.points:
        targets = data.resolved_targets()
        story += [Spacer(1, 4), *faces_section(data, width, min(250.0, frame_h * 0.36))]
        story += [KeepTogether([P("Where the misses went (all players)", "h2"),
                                quadrant_table(data.points, targets, width)])]
        story += [KeepTogether([P("By shot type and target (all players)", "h2"),
                                metrics_table(data.points, targets, width)])]
    story += [CondPageBreak(frame_h * 0.4), Spacer(1, 10), P("Exclusions, uncertainty and model validation", "h1"),
              Spacer(1, 2)]
    story += excluded_rows_section(excluded, width)
    if data.points:
        story += uncertainty_section(data, width) + validation_story(data, width, frame_h, "session")

    return build_pdf(path, story, size, f"{data.title} (staff report) \u2013 {session_line}",
                     title=f"{data.title}: {session_line}", subject=f"Shot accuracy of {session_line}",
                     keywords=data.keywords)
