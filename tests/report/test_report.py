"""The PDF from synthetic shots: pages, headline, the numbers printed, staff pages, errors."""

import math

import numpy as np
import pytest

from puckapp.analysis.accuracy import ShotPoint, accuracy_table
from puckapp.analysis.validation import validate
from puckapp.errors import PuckappError
from puckapp.report import ReportData, TargetSpec, write_report
from puckapp.report.charts import face_layout, shot_face
from puckapp.report.headline import direction, headline_lines, summarise
from puckapp.report.text import fmt

from .conftest import assert_valid_pdf, page_count, page_texts, pdf_text, player_data, synth


def test_player_report_single_session_has_headline_tables_and_every_shot(tmp_path):
    pts = synth(1, players=2, measured=False, dates=("2019-01-18",))
    data = player_data(pts)
    out = write_report(data, tmp_path / "p01.pdf", compress=False)
    assert out == tmp_path / "p01.pdf"
    assert_valid_pdf(out)
    pages = page_count(out)
    assert pages == 3                       # two of figures, then the rest of the per-shot table
    text = pdf_text(out)
    assert "Work on" in page_texts(out)[0] and "Accuracy" in page_texts(out)[0]
    for label in ("Shooting Accuracy Report", "Player report", "On target", "Typical miss",
                  "Grouping", "Spread", "Since last time", "Where the shots went",
                  "By shot type and target", "SD left\u2013right (cm)", "RMS radial distance (cm)",
                  "Where the misses went", "Missed the net", "18 Jan 2019", "McConnell Arena",
                  "Progress across sessions", "What the numbers mean", "Page 1 of 3",
                  "thesis Table 2", "Every shot", "First against last shots"):
        assert label in text, label
    assert "Model validation" not in text and "Bland" not in text
    for cell in accuracy_table(data.points):
        for v in (cell.mean_radial_cm, cell.grouping_cm, cell.mean_lr_cm, cell.sd_lr_cm,
                  cell.rms_radial_cm):
            assert fmt(v, 1) in text
        assert f"{fmt(cell.mean_speed_mps, 1)} ({fmt(3.6 * cell.mean_speed_mps, 0)})" in text


def test_headline_numbers_are_the_summary_of_all_shots(tmp_path):
    pts = synth(2, players=1, measured=False, dates=("2024-01-10",))
    s = summarise(pts)
    lines = dict(headline_lines(pts, pts, target_text="33 cm target"))
    assert lines["On target"].startswith(f"{fmt(s.on_target_pct, 0)} % \u2013 {s.n_on} of {s.n} shots")
    assert f"SD {fmt(s.sd_x_cm, 1)} cm left\u2013right and {fmt(s.sd_z_cm, 1)} cm up\u2013down" in lines["Spread"]
    assert f"RMS distance from the centre {fmt(s.rms_radial_cm, 1)} cm" in lines["Spread"]
    assert lines["Since last time"].startswith("no earlier session")
    xs = [100 * p.x_m for p in pts]
    assert s.sd_x_cm == pytest.approx(float(np.std(xs, ddof=1)))
    assert s.rms_radial_cm == pytest.approx(math.sqrt(np.mean([(100 * p.radial_m) ** 2 for p in pts])))
    text = pdf_text(write_report(player_data(pts), tmp_path / "h.pdf"))
    assert f"RMS distance from the centre {fmt(s.rms_radial_cm, 1)} cm" in text
    assert f"{s.n_on} of {s.n} shots hit the 33 cm target" in text


def test_change_since_the_previous_session_with_n(tmp_path):
    pts = synth(3, players=1, per_cell=5, measured=False)      # 6 or 7 shots a session
    last = [p for p in pts if p.session_date == "2024-02-07"]
    prev = [p for p in pts if p.session_date == "2024-01-24"]
    lines = dict(headline_lines(last, pts))
    a, b = summarise(prev), summarise(last)
    assert (f"this session ({b.n} shots) against 24 Jan 2024 ({a.n} shots): on target "
            f"{fmt(a.on_target_pct, 0)} % \u2192 {fmt(b.on_target_pct, 0)} %") in lines["Since last time"]
    assert "rough guide" in lines["Since last time"]          # fewer than 10 shots a session
    data = ReportData("P01", tuple(last), history=tuple(pts), targets=(TargetSpec("near"), TargetSpec("far")))
    text = pdf_text(write_report(data, tmp_path / "c.pdf"))
    # the single-session report shows the earlier sessions for context, with n on each point
    assert "10 Jan 2024" in text and "24 Jan 2024" in text and "this report" in text
    assert "Earlier sessions are shown for context" in text
    assert text.count(f"n = {b.n}") >= 2
    assert "fewer than 10 shots" in text


@pytest.mark.parametrize("x,z,words", [(0.0, 0.0, "centred"), (10, 0, "to the right"),
                                       (-10, 12, "high and to the left"), (0, -9, "low"),
                                       (-2.0, 1.0, "centred"), (5, -5, "low and to the right")])
def test_miss_direction_words(x, z, words):
    assert direction(x, z) == words


def test_staff_report_has_validation_welch_and_figures(tmp_path):
    pts = synth(2)
    data = player_data(pts, study_points=tuple(pts), staff=True)
    out = write_report(data, tmp_path / "staff.pdf", compress=False)
    text = pdf_text(out)
    for label in ("Staff report", "Staff pages", "Average values for all study participants",
                  "Model validation", "Mean absolute error", "Bland\u2013Altman plots",
                  "Welch's t-test", "Model and measurement on the target face",
                  "Every recorded shot of this report was analysed"):
        assert label in text, label
    v = validate(data.points)
    for c in v.mae:
        assert fmt(100 * c.mae_total_m, 2) in text
    for b in v.bland_altman:
        assert fmt(100 * b.loa_upper_m, 2) in text
    for c in accuracy_table(pts):
        assert fmt(c.grouping_cm, 1) in text        # the pooled study table
    hv = validate(pts).handedness
    for h in hv:
        assert fmt(h.t, 2) in text and fmt(h.df, 1) in text
    # the player pages come first, the same as in the player report
    player = write_report(player_data(pts, study_points=tuple(pts)), tmp_path / "p.pdf")
    assert page_count(out) > page_count(player) >= 2
    assert "Every shot" in pdf_text(out)


def test_only_one_target_measured_has_no_duplicate_all_rows(tmp_path):
    pts = [p for p in synth(4, players=2) if p.target == "near"]
    data = player_data(pts, staff=True, targets=(TargetSpec("near"),))
    text = pdf_text(write_report(data, tmp_path / "near.pdf"))
    assert "Near shots \u2013 X" in text
    assert "All shots \u2013 X" not in text       # identical to the near rows: left out


def test_empty_cells_and_a_target_without_shots(tmp_path):
    pts = [p for p in synth(3, players=1, measured=False, dates=("2024-03-01",))
           if p.target == "near" and p.shot_type == "wrist"]
    data = ReportData("P01", tuple(pts), targets=(TargetSpec("near"), TargetSpec("far")))
    out = write_report(data, tmp_path / "dash.pdf")
    text = pdf_text(out)
    assert "Far target \u00b7 0 shots" in text and "no shots at this target" in text
    assert "All shots" not in text.split("By shot type and target")[1].split("Where the misses")[0]


def test_letter_paper_and_trend(tmp_path):
    pts = synth(4, players=1, measured=False)
    out = write_report(ReportData("P01", tuple(pts), page_size="letter"), tmp_path / "letter.pdf",
                       compress=False)
    assert b"/MediaBox [ 0 0 612 792 ]" in out.read_bytes()
    pages = page_count(out)
    text = pdf_text(out)
    assert f"Page {pages} of {pages}" in text
    assert "Work on" in page_texts(out)[0] and "Accuracy" in page_texts(out)[0]
    assert "Progress across sessions" in text and "24 Jan 2024" in text and "95 % intervals" in text


def test_many_targets_flow_onto_more_pages(tmp_path):
    pts = [ShotPoint("wrist", tg, 0.1 * i, -0.05 * i, 25.0) for tg in ("near", "mid", "far", "top", "wide")
           for i in range(4)]
    out = write_report(ReportData("P09", tuple(pts)), tmp_path / "five.pdf")
    text = pdf_text(out)
    assert "Mid target" in text and "Wide target" in text and "(continued)" in text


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


def test_faces_share_one_scale_and_fit_their_box():
    pts = synth(6, players=1, per_cell=5, measured=False)
    near = [p for p in pts if p.target == "near"]
    far = [ShotPoint("wrist", "far", 1.2 * p.x_m, 1.5 * p.z_m, 25.0) for p in pts if p.target == "far"]
    targets = (TargetSpec("near"), TargetSpec("far"))
    for max_h in (180.0, 260.0):
        lay = face_layout(near + far, targets, 240.0, max_h)
        a = shot_face(near + far, targets[0], lay)
        b = shot_face(near + far, targets[1], lay)
        assert a.width == b.width <= 240.0 + 1e-6 and 0 < a.height == b.height <= max_h + 1e-6
        # one scale: the same 33 cm target is the same number of points wide on both faces
        assert lay.scale > 0 and math.isclose(lay.plot_w / (lay.x1 - lay.x0), lay.scale)
