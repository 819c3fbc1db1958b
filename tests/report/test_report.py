"""PDF report from synthetic shots: validity, page count, metrics text, errors and speed."""

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from puckapp.analysis.accuracy import ShotPoint, accuracy_table, session_accuracy
from puckapp.analysis.validation import validate
from puckapp.errors import PuckappError
from puckapp.report import ReportData, TargetSpec, write_report
from puckapp.report.charts import shot_chart
from puckapp.report.pdf import fmt

DATES = ("2024-01-10", "2024-01-24", "2024-02-07")


def synth(seed=0, players=9, per_cell=10, measured=True, dates=DATES):
    """players x (wrist, slap) x (near, far) x per_cell shots; 9 x 4 x 10 = 360 like the thesis."""
    rng = np.random.default_rng(seed)
    pts = []
    for k in range(players):
        hand = "L" if k % 2 else "R"
        bias = rng.normal(0, 0.15, 2)
        for st in ("wrist", "slap"):
            for tg in ("near", "far"):
                for i in range(per_cell):
                    e = bias + rng.normal(0, 0.3 if tg == "far" else 0.22, 2)
                    m = e + rng.normal(0, 0.03 if tg == "near" else 0.06, 2)
                    pts.append(ShotPoint(
                        st, tg, float(e[0]), float(e[1]),
                        float(rng.normal(29 if st == "slap" else 26, 2)),
                        player=f"P{k + 1:02d}", handedness=hand,
                        session_date=dates[i % len(dates)],
                        measured_x_m=float(m[0]) if measured else None,
                        measured_z_m=float(m[1]) if measured else None,
                        evaluation_y_m=(6.0 if tg == "near" else 10.0) if measured else None))
    return pts


def _unescape_pdf_string(s: bytes) -> str:
    out = bytearray()
    i = 0
    while i < len(s):
        c = s[i]
        if c == 0x5C and i + 1 < len(s):  # backslash
            nxt = s[i + 1:i + 4]
            m = re.match(rb"[0-7]{1,3}", nxt)
            if m:
                out.append(int(m.group(0), 8))
                i += 1 + len(m.group(0))
                continue
            out.append({ord("n"): 10, ord("r"): 13, ord("t"): 9}.get(s[i + 1], s[i + 1]))
            i += 2
            continue
        out.append(c)
        i += 1
    return out.decode("cp1252", errors="replace")


def pdf_text(path: Path, use_pdftotext: bool = True) -> str:
    """Page text (whitespace collapsed) via pdftotext when installed, else from the uncompressed
    content streams."""
    if use_pdftotext and shutil.which("pdftotext"):
        text = subprocess.run(["pdftotext", str(path), "-"], check=True,
                              capture_output=True).stdout.decode("utf-8", "replace")
    else:
        raw = path.read_bytes()
        text = "\n".join(_unescape_pdf_string(m)
                         for m in re.findall(rb"\(((?:[^()\\]|\\.)*)\) Tj", raw))
    return " ".join(text.split())


def page_count(path: Path) -> int:
    raw = path.read_bytes()
    n = len(re.findall(rb"/Type\s*/Page(?![s\w])", raw))
    counts = [int(c) for c in re.findall(rb"/Count\s+(\d+)", raw)]
    assert counts and max(counts) == n
    return n


def assert_valid_pdf(path: Path) -> None:
    raw = path.read_bytes()
    assert raw.startswith(b"%PDF-1.")
    assert raw.rstrip().endswith(b"%%EOF")
    assert b"startxref" in raw


def player_data(pts, player="P01", **kw):
    mine = tuple(p for p in pts if p.player == player)
    return ReportData(player=player, points=mine, handedness=mine[0].handedness,
                      facility="McConnell Arena", air_conditions="0.2 \u00b0C, 41 % RH",
                      targets=(TargetSpec("near"), TargetSpec("far")), **kw)


@pytest.mark.parametrize("use_pdftotext", [True, False])
def test_report_without_measurements_single_session(tmp_path, use_pdftotext):
    pts = synth(1, players=2, measured=False, dates=("2019-01-18",))
    data = player_data(pts)
    out = write_report(data, tmp_path / "p01.pdf", compress=False)
    assert out == tmp_path / "p01.pdf"
    assert_valid_pdf(out)
    assert page_count(out) == 2          # summary + shot charts; no trends, no validation
    text = pdf_text(out, use_pdftotext)
    for label in ("Mean Left-Right Distance (cm)", "Mean Vertical Distance (cm)",
                  "Mean Radial Distance (cm)", "Grouping Size (cm)", "Mean Shot Velocity (m/s)",
                  "On Target (%)", "Breakdown by Quadrant", "Shot Accuracy Chart",
                  "Jan 18, 2019", "McConnell Arena", "negative numbers are left of the target"):
        assert label in text, label
    assert "Model Validation" not in text
    for cell in accuracy_table(data.points):
        assert fmt(cell.mean_radial_cm) in text
        assert fmt(cell.grouping_cm) in text
        assert fmt(cell.mean_lr_cm) in text


def test_full_report_with_measurements_study_and_trends(tmp_path):
    pts = synth(2)
    data = player_data(pts, study_points=tuple(pts))
    out = write_report(data, tmp_path / "full.pdf", compress=False)
    assert_valid_pdf(out)
    # summary, charts, study averages + trends, validation tables, Bland-Altman plots, E vs M (Fig. 6)
    assert page_count(out) == 6
    text = pdf_text(out)
    for label in ("Average Values for All Study Participants", "Trends by Session",
                  "Model Validation", "Bland-Altman Plots", "Mean absolute error", "Handedness",
                  "Model and Measurement on the Target Face"):
        assert label in text, label
    v = validate(data.points)
    for c in v.mae:
        assert f"{100 * c.mae_total_m:.2f}" in text
    for b in v.bland_altman:
        assert f"{100 * b.loa_upper_m:.2f}" in text
    for c in accuracy_table(pts):
        assert fmt(c.grouping_cm) in text        # pooled study table


def test_empty_cells_show_dash_and_no_shot_target(tmp_path):
    pts = [p for p in synth(3, players=1, measured=False, dates=("2024-03-01",))
           if not (p.shot_type == "wrist" and p.target == "far")]
    data = ReportData("P01", tuple(p for p in pts if p.target == "near"),
                      targets=(TargetSpec("near"), TargetSpec("far")))
    out = write_report(data, tmp_path / "dash.pdf", compress=False)
    assert page_count(out) == 2
    text = pdf_text(out)
    assert "\u2013" in text
    assert "No shots at this target" in text


def test_trends_from_given_session_accuracy_and_letter_paper(tmp_path):
    pts = synth(4, players=1, measured=False)
    ses = tuple(session_accuracy(pts))
    data = ReportData("P01", tuple(pts), session_accuracy=ses, page_size="letter",
                      sessions=DATES)
    out = write_report(data, tmp_path / "letter.pdf", compress=False)
    raw = out.read_bytes()
    assert b"/MediaBox [ 0 0 612 792 ]" in raw
    assert page_count(out) == 3
    text = pdf_text(out)
    assert "Trends by Session" in text and "Jan 24, 2024" in text


def test_many_targets_flow_onto_more_chart_pages(tmp_path):
    pts = [ShotPoint("wrist", tg, 0.1 * i, -0.05 * i, 25.0) for tg in ("near", "mid", "far")
           for i in range(4)]
    out = write_report(ReportData("P09", tuple(pts)), tmp_path / "three.pdf", compress=False)
    assert page_count(out) == 3
    assert "Mid target" in pdf_text(out)


def test_errors_are_puckapp_errors(tmp_path):
    data = ReportData("P01", tuple(synth(5, players=1, per_cell=2, measured=False)))
    with pytest.raises(PuckappError, match="page size"):
        write_report(ReportData("P01", data.points, page_size="A5"), tmp_path / "x.pdf")
    bad = ReportData("P01", data.points + (ShotPoint("wrist", "near", float("nan"), 0.0, 25.0),))
    with pytest.raises(PuckappError, match="finite"):
        write_report(bad, tmp_path / "bad.pdf")
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a directory")
    with pytest.raises(PuckappError, match="file.txt"):
        write_report(data, blocker / "sub" / "x.pdf")


def test_shot_chart_fits_requested_box():
    pts = synth(6, players=1, per_cell=5, measured=False)
    for max_h in (250.0, 400.0):
        d = shot_chart(pts, TargetSpec("near"), 480.0, max_h)
        assert d.width == 480.0 and 0 < d.height <= max_h + 1e-6


def test_all_study_reports_are_written(tmp_path):
    """Nine reports of a 360-shot study; how long they take is `puckapp bench` (study_reports_s)."""
    pts = synth(7)          # 360 shots, 9 players
    players = sorted({p.player for p in pts})
    for pl in players:
        write_report(player_data(pts, pl, study_points=tuple(pts)), tmp_path / f"{pl}.pdf")
    assert all((tmp_path / f"{pl}.pdf").stat().st_size > 10_000 for pl in players)
