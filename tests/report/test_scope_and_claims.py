"""Issue 21: every pool is the report's own (demo + study load), the claims hold, page 1's new figures.

The store fixture: `puckapp demo` (two players, sessions 1-2 on 14 Nov and 12 Dec 2026), Alex's staff
report read, then `puckapp study load` of a two-player study on the same two dates (sessions 3-4).
"""

from __future__ import annotations

import contextlib
import io
import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from puckapp.analysis.accuracy import ShotPoint
from puckapp.analysis.spread import dispersion_ellipse, normalised_errors, shot_type_ellipses
from puckapp.cli.main import main
from puckapp.report import ReportData, write_report
from puckapp.report.export import read_export
from puckapp.report.figures import player_figures
from puckapp.report.headline import change_test, headline_lines, work_on
from puckapp.report.text import fmt

from .conftest import pdf_text


def _cli(*argv) -> dict | str:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    assert code == 0, err.getvalue()
    text = out.getvalue()
    return json.loads(text) if "--json" in argv else text


@pytest.fixture(scope="module")
def demo_and_study(tmp_path_factory):
    from puckapp.capture.study import DEFAULT_PLAYERS, StudySpec, make_study

    root = tmp_path_factory.mktemp("scope")
    data = root / "data"
    _cli("demo", "--data", data, "--out", root / "demo" / "alex.pdf", "--json")
    before = _cli("report", "--player", "Alex Tremblay", "--staff", "--no-pdf", "--json", "--data", data)
    study = make_study(root / "study", StudySpec(seed=7, players=DEFAULT_PLAYERS[:2]))
    _cli("study", "load", study.folder, "--data", data, "--json")
    return data, root, before


def _export(data, root) -> pd.DataFrame:
    out = root / "all.csv"
    _cli("export", "--all", "--format", "csv", "--out", out, "--data", data, "--json")
    return read_export(out, "csv")


def test_a_staff_report_pools_exactly_the_player_s_sessions_and_equals_pandas(demo_and_study):
    data, root, _ = demo_and_study
    name = "Ana Lindqvist"
    rep = _cli("report", "--player", name, "--staff", "--out", root / "ana.pdf", "--json", "--data", data)
    df = _export(data, root)
    own_sessions = sorted(df.loc[df.player == name, "session_id"].unique().tolist())
    pool = rep["pool"]
    assert pool["sessions"] == own_sessions                 # not the demo's sessions of the same dates
    ok = df[df.session_id.isin(own_sessions) & (df.status == "ok")].copy()
    assert pool["shots"] == len(ok)
    assert sorted(pool["players"]) == sorted(ok.player.unique())
    assert pool["text"] == (f"all players of sessions {own_sessions[0]} and {own_sessions[1]}: "
                            f"{len(pool['players'])} players, {len(ok)} shots")
    # The study-average cells, recomputed with pandas from the export of those sessions.
    ok["r"] = np.hypot(ok.predicted_x_cm, ok.predicted_z_cm)
    for cell in pool["study_cells"]:
        g = ok[(ok.shot_type == cell["shot_type"]) & (ok.target == cell["target"])]
        assert cell["n"] == len(g)
        assert cell["on_target_pct"] == pytest.approx(100 * g.on_target.astype(bool).mean())
        assert cell["mean_lr_cm"] == pytest.approx(g.predicted_x_cm.mean())
        assert cell["mean_vertical_cm"] == pytest.approx(g.predicted_z_cm.mean())
        assert cell["mean_radial_cm"] == pytest.approx(g.r.mean())
        assert cell["rms_radial_cm"] == pytest.approx(math.sqrt((g.r ** 2).mean()))
        assert cell["sd_lr_cm"] == pytest.approx(g.predicted_x_cm.std(ddof=1))
        assert cell["mean_speed_mps"] == pytest.approx(g.launch_speed_mps.mean())
    # The handedness test as printed: Welch's t of the model error, left against right.
    for h in rep["pool"]["handedness"]:
        col = f"error_{h['axis']}_cm"
        left, right = ok.loc[ok.hand == "L", col].dropna(), ok.loc[ok.hand == "R", col].dropna()
        t = stats.ttest_ind(left, right, equal_var=False)
        assert (h["n_left"], h["n_right"]) == (len(left), len(right))
        assert h["t"] == pytest.approx(t.statistic) and h["p"] == pytest.approx(t.pvalue)
    # Her header lists only her sessions: not the demo rink on the same dates.
    text = pdf_text(root / "ana.pdf")
    assert "Demo rink" not in text
    assert f"all players of sessions {own_sessions[0]} and {own_sessions[1]}" in text


def test_loading_unrelated_data_changes_no_number_of_an_existing_report(demo_and_study):
    data, _, before = demo_and_study
    after = _cli("report", "--player", "Alex Tremblay", "--staff", "--no-pdf", "--json", "--data", data)
    assert after == before
    assert after["pool"]["sessions"] == [1, 2]
    # The page-1 figures of --json: the demo's Alex is the reviewer's 26 -> 18 % at n = 39 each.
    since = after["since_last"]
    assert (since["n_previous"], since["n_current"]) == (39, 39)
    assert (round(since["on_target_pct_previous"]), round(since["on_target_pct_current"])) == (26, 18)
    assert since["within_chance"] is True and since["p_on_target"] == pytest.approx(
        stats.fisher_exact([[10, 29], [7, 32]])[1])
    assert after["work_on"] and len(after["work_on"]) < 160
    for e in after["ellipse"].values():
        assert e["sd_major_cm"] >= e["sd_minor_cm"] > 0 and -90 < e["angle_deg"] <= 90


def _pts(k_on: int, n: int, date: str, seed: int) -> list[ShotPoint]:
    """n shots, k_on of them on the 33 cm target, the rest 30-60 cm out."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        r = rng.uniform(0.0, 0.15) if i < k_on else rng.uniform(0.3, 0.6)
        a = rng.uniform(0, 2 * math.pi)
        out.append(ShotPoint("wrist", "near", r * math.cos(a), r * math.sin(a), 27.0, session_date=date))
    return out


def test_since_last_time_says_within_chance_for_26_to_18_percent_at_n_39():
    before, after = _pts(10, 39, "2026-11-14", 1), _pts(7, 39, "2026-12-12", 2)
    t = change_test(before, after)
    assert t.p_on_target == pytest.approx(stats.fisher_exact([[10, 29], [7, 32]])[1])
    assert t.p_on_target > 0.5 and t.within_chance
    lines = dict(headline_lines(after, before + after))
    assert "26 % \u2192 18 %" in lines["Since last time"]
    assert "within chance" in lines["Since last time"]
    fig = player_figures(after, before + after, after)["since_last"]
    assert fig["within_chance"] is True
    assert fig["p_on_target"] == pytest.approx(t.p_on_target)
    assert fig["p_distance"] == pytest.approx(stats.ttest_ind([p.radial_m for p in before],
                                                              [p.radial_m for p in after],
                                                              equal_var=False).pvalue)
    # A real change is not called chance.
    big = change_test(_pts(5, 40, "a", 3), _pts(35, 40, "b", 4))
    assert big.p_on_target < 1e-6 and not big.within_chance


def test_the_ellipse_axes_are_the_eigen_decomposition_of_the_covariance():
    rng = np.random.default_rng(5)
    xy = rng.multivariate_normal([4.0, -7.0], [[90.0, 35.0], [35.0, 40.0]], size=60)
    e = dispersion_ellipse(xy[:, 0], xy[:, 1])
    vals, vecs = np.linalg.eig(np.cov(xy.T))
    i = int(np.argmax(vals))
    assert e.sd_major_cm == pytest.approx(math.sqrt(vals.max()))
    assert e.sd_minor_cm == pytest.approx(math.sqrt(vals.min()))
    v = vecs[:, i]
    a = math.radians(e.angle_deg)
    assert abs(v[0] * math.cos(a) + v[1] * math.sin(a)) == pytest.approx(1.0)   # same axis
    assert -90 < e.angle_deg <= 90
    assert (e.centre_x_cm, e.centre_z_cm) == pytest.approx(tuple(xy.mean(axis=0)))
    # The 1 sigma outline is the set u' C^-1 u = 1.
    cinv = np.linalg.inv(np.cov(xy.T))
    for x, z in e.outline(1.0, 16):
        u = np.array([x - e.centre_x_cm, z - e.centre_z_cm])
        assert u @ cinv @ u == pytest.approx(1.0)
    assert dispersion_ellipse([1.0, 2.0], [3.0, 4.0]) is None      # two shots make no ellipse
    pts = [ShotPoint("slap", "near", x / 100, z / 100, 30.0) for x, z in xy]
    fig = player_figures(pts, pts, pts)["ellipse"]["slap"]
    assert fig["sd_major_cm"] == pytest.approx(e.sd_major_cm)
    assert fig["angle_deg"] == pytest.approx(e.angle_deg)
    assert set(shot_type_ellipses(pts)) == {"slap"}


def test_up_to_prints_the_largest_single_shot_not_the_rms(tmp_path):
    rng = np.random.default_rng(2)
    pts = []
    for i in range(12):
        x, z = rng.normal(0, 0.2, 2)
        d = rng.normal(0, 0.03, 2)
        pts.append(ShotPoint("wrist", "near", float(x), float(z), 27.0, session_date="2026-11-14",
                             measured_x_m=float(x - d[0]), measured_z_m=float(z - d[1]),
                             evaluation_y_m=6.0, sigma_x_m=0.002, sigma_z_m=0.003, sigma_corr=0.1))
    ne = normalised_errors(pts)
    ratios = [max(abs(100 * (p.x_m - p.measured_x_m)) / 0.2, abs(100 * (p.z_m - p.measured_z_m)) / 0.3)
              for p in pts]
    assert ne.max_ratio == pytest.approx(max(ratios))
    assert ne.max_ratio > max(ne.rms_x, ne.rms_z)
    out = write_report(ReportData("Ana", tuple(pts), staff=True), tmp_path / "s.pdf")
    text = pdf_text(out)
    assert f"largest single shot's D is {fmt(max(ratios), 1)} times its σ" in text
    assert f"RMS of D/σ is {fmt(max(ne.rms_x, ne.rms_z), 1)}" in text
    assert "up to" not in text


def test_work_on_follows_the_documented_rules():
    def at(xz, st="wrist"):
        return [ShotPoint(st, "near", x / 100, z / 100, 27.0) for x, z in xz]
    assert work_on(at([(0, 0)] * 2)).startswith("Take more shots")
    assert work_on(at([(1, 1)] * 9 + [(40, 0)])).startswith("Keep it up")
    wrist = at([(2, 2)] * 6)
    slap = at([(40, 30)] * 5 + [(2, 0)], "slap")
    assert work_on(wrist + slap).startswith("Work on the slap shot")
    high_left = at([(-30 + d, 25 + d) for d in (-2, -1, 0, 1, 2, 0)])
    assert work_on(high_left) == ("Aim: your shots land 25 cm high and 30 cm left of centre on "
                                  "average; aim lower and to the right to centre them.")
    scattered = at([(-40, 0), (40, 0), (0, 40), (0, -40), (30, 30), (-30, -30)])
    assert work_on(scattered).startswith("Work on consistency")


def test_a_shot_at_the_edge_is_called_on_the_edge_within_the_position_error():
    from puckapp.analysis.validation import THESIS_MAE_TOTAL_CM, on_the_edge, position_accuracy

    pts = [ShotPoint("wrist", "near", r, 0.0, 27.0) for r in (0.0, 0.17, 0.40)]
    acc = position_accuracy(pts, pts)                       # nothing measured: the thesis's MAE
    a = acc[("wrist", "near")]
    assert (a.source, a.error_cm) == ("thesis", THESIS_MAE_TOTAL_CM[("wrist", "near")])
    assert [on_the_edge(p, a.error_cm) for p in pts] == [False, True, False]
    lines = dict(headline_lines(pts, pts, accuracy=acc))
    assert "1 shot lands within that of the target's edge" in lines["Accuracy"]
    assert "Table 3" in lines["Accuracy"] and "marker noise" not in lines["Spread"]


def test_a_mixed_model_is_validated_per_model_and_all_shots_list_their_distances(tmp_path):
    import dataclasses

    from puckapp.analysis.validation import mae_cell

    from .conftest import player_data, synth

    pts = [dataclasses.replace(p, model="default model" if i % 2 else "calibrated model profile 'rink'")
           for i, p in enumerate(synth(6, players=2))]
    data = player_data(pts, staff=True, study_points=tuple(pts))
    text = pdf_text(write_report(data, tmp_path / "mixed.pdf"))
    assert "Validation per model" in text
    mine = [p for p in data.points]
    for i, name in enumerate(("calibrated model profile 'rink'", "default model"), 1):
        assert f"Model {i}: {name}" in text
        sel = [p for p in mine if p.model == name and p.shot_type == "wrist" and p.target == "near"]
        assert fmt(100 * mae_cell(sel, "wrist", "near").mae_total_m, 2) in text
    assert "All shots 40" in text and "6.0, 10.0" in text            # not their mean 8.0


def test_file_names_wrap_at_separators_only():
    from reportlab.pdfbase.pdfmetrics import stringWidth

    from puckapp.report.text import FONT, register_fonts, wrap_path

    register_fonts()
    out = wrap_path("s2_alex_wrist_near_04.csv (shot 84)", 8.6, 60)
    lines = out.split("<br/>")
    assert len(lines) > 1 and "".join(lines).replace(" ", "") == "s2_alex_wrist_near_04.csv(shot84)"
    assert all(stringWidth(x, FONT, 8.6) <= 60 for x in lines[:-1])
    name, pos = "s2_alex_wrist_near_04.csv (shot 84)", 0
    for x in lines[:-1]:                      # every break falls right after a separator or space
        pos = name.index(x, pos) + len(x)
        assert name[pos - 1] in "_-./ " or name[pos] == " ", x


def test_on_letter_paper_the_bland_altman_heading_sits_with_its_plots(tmp_path):
    from .conftest import page_texts, player_data, synth

    pts = synth(8, players=4)
    data = player_data(pts, staff=True, study_points=tuple(pts), page_size="letter")
    pages = page_texts(write_report(data, tmp_path / "letter.pdf"))
    page = next(p for p in pages if "Bland\u2013Altman plots" in p)
    assert "direction (n =" in page.split("Bland\u2013Altman plots", 1)[1]
