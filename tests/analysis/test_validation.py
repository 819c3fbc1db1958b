"""Validation statistics against hand formulas (t-tests, Bland-Altman, regression)."""

import math
import warnings

import numpy as np
import pytest
from scipy import stats

from puckapp.analysis.accuracy import ShotPoint
from puckapp.analysis.validation import (
    bland_altman, handedness_ttest, mae_cell, mae_table, paired_ttest, validate,
)


def make_points(seed=0, n=40):
    rng = np.random.default_rng(seed)
    pts = []
    for i in range(n):
        mx, mz = rng.normal(0.0, 0.3, 2)
        hand = "L" if i % 3 else "R"
        dx = rng.normal(0.015 if hand == "L" else -0.018, 0.04) - 0.02 * mx
        dz = rng.normal(-0.01, 0.03)
        pts.append(ShotPoint(
            "wrist" if i % 2 else "slap", "near" if i % 4 < 2 else "far",
            float(mx + dx), float(mz + dz), 28.0, handedness=hand,
            measured_x_m=float(mx), measured_z_m=float(mz),
            evaluation_y_m=6.0 if i % 4 < 2 else 10.0))
    return pts


def arrays(pts, axis):
    if axis == "x":
        return (np.array([p.x_m for p in pts]), np.array([p.measured_x_m for p in pts]))
    return (np.array([p.z_m for p in pts]), np.array([p.measured_z_m for p in pts]))


def test_mae_by_condition():
    pts = make_points()
    table = mae_table(pts)
    assert [(c.shot_type, c.target) for c in table] == [
        ("wrist", "near"), ("wrist", "far"), ("slap", "near"), ("slap", "far")]
    for c in table:
        sel = [p for p in pts if p.shot_type == c.shot_type and p.target == c.target]
        dx = [p.x_m - p.measured_x_m for p in sel]
        dz = [p.z_m - p.measured_z_m for p in sel]
        assert c.n == len(sel)
        assert c.mae_x_m == pytest.approx(sum(abs(v) for v in dx) / len(sel))
        assert c.mae_z_m == pytest.approx(sum(abs(v) for v in dz) / len(sel))
        assert c.mae_total_m == pytest.approx(
            sum(math.hypot(a, b) for a, b in zip(dx, dz)) / len(sel))
        assert c.mean_evaluation_y_m == pytest.approx(6.0 if c.target == "near" else 10.0)


def test_unmeasured_points_are_ignored():
    pts = make_points()
    extra = [ShotPoint("wrist", "near", 5.0, 5.0, 20.0)]
    assert mae_cell(pts + extra, "a", "b") == mae_cell(pts, "a", "b")
    empty = validate(extra)
    assert empty.n == 0 and empty.mae == () and empty.bland_altman == ()


@pytest.mark.parametrize("axis", ["x", "z"])
def test_paired_ttest_hand_formula(axis):
    pts = make_points(1)
    e, m = arrays(pts, axis)
    d = e - m
    n = len(d)
    t = d.mean() / (d.std(ddof=1) / math.sqrt(n))
    p = 2 * stats.t.sf(abs(t), n - 1)
    r = paired_ttest(pts, axis)
    assert r.t == pytest.approx(t) and r.p == pytest.approx(p) and r.df == n - 1
    assert r.mean_estimated_m == pytest.approx(e.mean())
    assert r.sd_measured_m == pytest.approx(m.std(ddof=1))


@pytest.mark.parametrize("axis", ["x", "z"])
def test_bland_altman_and_proportional_bias(axis):
    pts = make_points(2, 60)
    e, m = arrays(pts, axis)
    d = e - m
    ba = bland_altman(pts, axis)
    sd = math.sqrt(((d - d.mean()) ** 2).sum() / (len(d) - 1))
    assert ba.bias_m == pytest.approx(d.mean())
    assert ba.sd_m == pytest.approx(sd)
    assert ba.loa_upper_m == pytest.approx(d.mean() + 1.96 * sd)
    assert ba.loa_lower_m == pytest.approx(d.mean() - 1.96 * sd)
    # Least squares slope of D on M and its standard error by formula.
    mc = m - m.mean()
    c = (mc * (d - d.mean())).sum() / (mc**2).sum()
    resid = d - d.mean() - c * mc
    se = math.sqrt((resid**2).sum() / (len(d) - 2) / (mc**2).sum())
    assert ba.slope == pytest.approx(c)
    assert ba.slope_stderr == pytest.approx(se)
    assert ba.slope_p == pytest.approx(2 * stats.t.sf(abs(c / se), len(d) - 2))
    assert ba.intercept_m == pytest.approx(ba.bias_m)     # eq. 6: D = D_bar + c M (M centred)
    assert np.allclose(ba.difference_m, d) and np.allclose(ba.measured_m, m)


def test_proportional_bias_recovered():
    # D = 0.01 - 0.05 M exactly plus tiny noise: slope near -0.05 and significant.
    rng = np.random.default_rng(5)
    m = rng.uniform(-0.5, 0.5, 50)
    d = 0.01 - 0.05 * m + rng.normal(0, 0.001, 50)
    pts = [ShotPoint("wrist", "near", float(mi + di), 0.0, 25.0, measured_x_m=float(mi),
                     measured_z_m=0.0) for mi, di in zip(m, d)]
    ba = bland_altman(pts, "x")
    assert ba.slope == pytest.approx(-0.05, abs=0.002)
    assert ba.slope_p < 1e-6


def errors_by_hand(pts, axis):
    """D = E - M of the left- and of the right-handed shooters' shots, by hand."""
    def d_of(h):
        e, m = arrays([p for p in pts if p.handedness == h], axis)
        return e - m
    return d_of("L"), d_of("R")


@pytest.mark.parametrize("axis", ["x", "z"])
def test_handedness_student_t(axis):
    pts = make_points(3, 80)
    dl, dr = errors_by_hand(pts, axis)
    nl, nr = len(dl), len(dr)
    sp2 = ((nl - 1) * dl.var(ddof=1) + (nr - 1) * dr.var(ddof=1)) / (nl + nr - 2)
    t = (dl.mean() - dr.mean()) / math.sqrt(sp2 * (1 / nl + 1 / nr))
    h = handedness_ttest(pts, axis, equal_var=True)
    assert h.method == "Student's t-test"
    assert (h.n_left, h.n_right, h.df) == (nl, nr, nl + nr - 2)
    assert h.t == pytest.approx(t)
    assert h.p == pytest.approx(2 * stats.t.sf(abs(t), nl + nr - 2))
    assert h.mean_left_m == pytest.approx(dl.mean())


@pytest.mark.parametrize("axis", ["x", "z"])
def test_handedness_welch_t_is_the_default(axis):
    pts = make_points(3, 80)
    dl, dr = errors_by_hand(pts, axis)
    vl, vr = dl.var(ddof=1) / len(dl), dr.var(ddof=1) / len(dr)
    t = (dl.mean() - dr.mean()) / math.sqrt(vl + vr)
    df = (vl + vr) ** 2 / (vl ** 2 / (len(dl) - 1) + vr ** 2 / (len(dr) - 1))
    h = handedness_ttest(pts, axis)
    assert h.method == "Welch's t-test"
    assert h.t == pytest.approx(t) and h.df == pytest.approx(df)
    assert h.p == pytest.approx(2 * stats.t.sf(abs(t), df))


def test_handedness_effect_detected_in_x():
    h = handedness_ttest(make_points(4, 200), "x")
    assert h.mean_left_m > h.mean_right_m and h.p < 0.01


def test_small_samples_give_nan_without_warnings():
    one = make_points(6, 1)
    two = make_points(6, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s1 = validate(one)
        assert math.isnan(s1.paired[0].t) and math.isnan(s1.bland_altman[0].sd_m)
        assert math.isnan(s1.bland_altman[0].slope)
        assert s1.bland_altman[0].bias_m == pytest.approx(one[0].x_m - one[0].measured_x_m)
        s2 = validate(two)
        assert math.isnan(s2.bland_altman[-1].slope)       # regression needs n >= 3
        assert all(math.isnan(h.t) for h in s2.handedness)
        # Constant D: t undefined, no warning.
        same = [ShotPoint("wrist", "near", 0.1, 0.1, 25.0, measured_x_m=0.0, measured_z_m=0.0)] * 5
        r = paired_ttest(same, "x")
        assert math.isnan(r.t) and r.df == 4
        assert math.isnan(bland_altman(same, "x").slope)   # constant M


def test_validate_structure():
    s = validate(make_points(7))
    assert s.n == 40
    assert [(b.label, b.axis) for b in s.bland_altman] == [
        ("near", "x"), ("near", "z"), ("far", "x"), ("far", "z"), ("all", "x"), ("all", "z")]
    assert [(p.label, p.axis) for p in s.paired][:2] == [("all", "x"), ("all", "z")]
    assert s.mae_all.n == 40
