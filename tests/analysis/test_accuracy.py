"""Appendix B metrics on constructed shots with hand-computed expectations."""

import json
import math

import numpy as np
import pytest

from puckapp.analysis.accuracy import (
    JSON_KEYS, QUADRANT_KEYS, ShotPoint, accuracy_cell, accuracy_table, quadrant_breakdown,
    quadrant_of, session_accuracy, study_average_table,
)
from puckapp.analysis.geometry import minimum_enclosing_circle

R = 0.327 / 2


def sp(x, z, st="wrist", tg="near", v=25.0, **kw):
    return ShotPoint(st, tg, x, z, v, **kw)


def test_quadrant_counts_on_constructed_points():
    pts = [
        sp(0.0, 0.0), sp(0.10, 0.10),                 # on target
        sp(R, 0.0),                                   # exactly on the rim: on target
        sp(-0.5, 0.3), sp(-0.4, 0.4),                 # top left
        sp(0.5, 0.45),                                # top right
        sp(-0.3, -0.3),                               # bottom left
        sp(0.2, -0.7), sp(0.6, -0.2), sp(0.9, -0.1),  # bottom right
    ]
    q = quadrant_breakdown(pts)
    assert q == pytest.approx({"on_target": 30.0, "top_left": 20.0, "top_right": 10.0,
                               "bottom_left": 10.0, "bottom_right": 30.0, "missed_net": 0.0})
    assert sum(q.values()) == pytest.approx(100.0)


def test_missed_the_net_is_its_own_category():
    # Net 183 x 122 cm on the ice; target centre 76 cm up, so the net spans z -0.76 .. +0.46 m.
    assert quadrant_of(sp(0.915, 0.0)) == "top_right"          # on the post: inside
    assert quadrant_of(sp(0.92, 0.0)) == "missed_net"          # wide right
    assert quadrant_of(sp(-0.95, -0.3)) == "missed_net"        # wide left
    assert quadrant_of(sp(0.1, 0.46)) == "top_right"           # on the crossbar
    assert quadrant_of(sp(0.1, 0.47)) == "missed_net"          # over the bar
    assert quadrant_of(sp(0.2, -0.9)) == "missed_net"          # below the ice line
    assert quadrant_of(sp(0.95, 0.0, net_offset_x_m=0.1)) == "top_right"
    q = quadrant_breakdown([sp(0.0, 0.0), sp(0.5, 0.2), sp(1.5, 0.0), sp(0.0, 0.8)])
    assert q["missed_net"] == pytest.approx(50.0) and q["top_right"] == pytest.approx(25.0)


def test_spread_metrics_match_hand_computation():
    xs, zs = [0.1, -0.3, 0.4, 0.0], [0.2, 0.1, -0.5, 0.05]
    c = accuracy_cell([sp(x, z) for x, z in zip(xs, zs)], "wrist", "near")
    assert c.sd_lr_cm == pytest.approx(100 * np.std(xs, ddof=1))
    assert c.sd_vertical_cm == pytest.approx(100 * np.std(zs, ddof=1))
    assert c.rms_radial_cm == pytest.approx(100 * math.sqrt(np.mean(np.square(xs) + np.square(zs))))
    one = accuracy_cell([sp(0.3, 0.4)], "wrist", "near")
    assert math.isnan(one.sd_lr_cm) and one.rms_radial_cm == pytest.approx(50.0)


def test_intervals_and_trend():
    from scipy import stats

    from puckapp.analysis.accuracy import mean_interval, proportion_interval, session_trend

    lo, hi = proportion_interval(3, 10)          # Wilson 95 %: 10.8 % .. 60.3 %
    z = stats.norm.ppf(0.975)
    centre = (0.3 + z * z / 20) / (1 + z * z / 10)
    half = z / (1 + z * z / 10) * math.sqrt(0.3 * 0.7 / 10 + z * z / 400)
    assert (lo, hi) == pytest.approx((100 * (centre - half), 100 * (centre + half)))
    v = [1.0, 2.0, 3.0, 4.0]
    mlo, mhi = mean_interval(v)
    h = stats.t.ppf(0.975, 3) * np.std(v, ddof=1) / 2
    assert (mlo, mhi) == pytest.approx((2.5 - h, 2.5 + h))
    assert all(math.isnan(x) for x in mean_interval([1.0]) + proportion_interval(0, 0))
    pts = [sp(0.0, 0.0, session_date="2024-02-01"), sp(0.5, 0.0, session_date="2024-01-01"),
           sp(0.1, 0.0, session_date="2024-02-01")]
    tr = session_trend(pts)
    assert [t.date for t in tr] == ["2024-01-01", "2024-02-01"]
    assert (tr[1].n, tr[1].n_on_target, tr[1].on_target_pct) == (2, 2, 100.0)
    assert tr[1].mean_radial_cm == pytest.approx(5.0)


def test_axis_ties_go_right_and_top():
    assert quadrant_of(sp(0.0, 0.4)) == "top_right"
    assert quadrant_of(sp(0.0, -0.5)) == "bottom_right"
    assert quadrant_of(sp(-0.5, 0.0)) == "top_left"
    assert quadrant_of(sp(0.5, 0.0)) == "top_right"
    assert quadrant_of(sp(R * 1.0001, 0.0)) == "top_right"
    # The target's own diameter decides on-target.
    assert quadrant_of(sp(0.3, 0.0, target_diameter_m=0.61)) == "on_target"


def test_cell_metrics_match_hand_computation():
    xs = [0.1, -0.3, 0.4, 0.0]
    zs = [0.2, 0.1, -0.5, 0.05]
    vs = [24.0, 26.0, 25.0, 27.0]
    pts = [sp(x, z, v=v) for x, z, v in zip(xs, zs, vs)]
    c = accuracy_cell(pts, "wrist", "near")
    assert c.n == 4
    assert c.mean_lr_cm == pytest.approx(100 * sum(xs) / 4)
    assert c.mean_vertical_cm == pytest.approx(100 * sum(zs) / 4)
    assert c.mean_radial_cm == pytest.approx(100 * sum(math.hypot(x, z) for x, z in zip(xs, zs)) / 4)
    assert c.mean_speed_mps == pytest.approx(25.5)
    assert c.on_target_pct == pytest.approx(25.0)        # only (0, 0.05)
    # Farthest pair (-0.3,0.1)-(0.4,-0.5): the circle on it contains all, so it is the MEC.
    d_pair = math.hypot(0.7, 0.6)
    cx, cz = 0.05, -0.2
    assert all(math.hypot(x - cx, z - cz) <= d_pair / 2 + 1e-12 for x, z in zip(xs, zs))
    assert c.grouping_cm == pytest.approx(100 * d_pair)


def test_grouping_is_not_a_bounding_box():
    # Equilateral triangle of side 1 m: MEC diameter 2/sqrt(3) m, bounding-box diagonal differs.
    pts = [sp(0, 0), sp(1, 0), sp(0.5, math.sqrt(3) / 2)]
    assert accuracy_cell(pts, "wrist", "near").grouping_cm == pytest.approx(200 / math.sqrt(3))
    assert accuracy_cell(pts[:1], "wrist", "near").grouping_cm == 0.0


def test_empty_cell_is_nan_and_json_null():
    c = accuracy_cell([], "slap", "far")
    assert c.n == 0 and math.isnan(c.mean_radial_cm) and math.isnan(c.quadrants["on_target"])
    j = c.to_json()
    assert j["mean_radial_cm"] is None and j["quadrants"]["top_left"] is None
    json.dumps(j, allow_nan=False)


def test_table_order_and_json_contract():
    pts = [sp(0.1, 0.1, "slap", "far"), sp(0.2, 0.0, "wrist", "far"), sp(0.0, 0.3, "slap", "near"),
           sp(0.5, 0.5, "wrist", "near"), sp(0.1, 0.0, "wrist", "mid")]
    table = accuracy_table(pts)
    assert [(c.shot_type, c.target) for c in table] == [
        ("wrist", "near"), ("wrist", "far"), ("wrist", "mid"), ("slap", "near"), ("slap", "far")]
    for c in table:
        j = c.to_json()
        assert tuple(j) == JSON_KEYS
        assert tuple(j["quadrants"]) == QUADRANT_KEYS
        json.dumps(j, allow_nan=False)


def test_study_averages_pooled_vs_player_mean():
    rng = np.random.default_rng(3)
    pts = []
    for pl, n, off in (("A", 3, -0.4), ("B", 7, 0.3)):
        for _ in range(n):
            x, z = rng.normal([off, 0.0], 0.1)
            pts.append(sp(float(x), float(z), player=pl, v=float(rng.uniform(20, 30))))
    pooled = study_average_table(pts)[0]
    assert pooled == accuracy_table(pts)[0]
    assert pooled.grouping_cm == pytest.approx(
        100 * minimum_enclosing_circle([(p.x_m, p.z_m) for p in pts]).diameter)
    pm = study_average_table(pts, "player_mean")[0]
    a = accuracy_cell([p for p in pts if p.player == "A"], "wrist", "near")
    b = accuracy_cell([p for p in pts if p.player == "B"], "wrist", "near")
    assert pm.n == 10
    assert pm.mean_lr_cm == pytest.approx((a.mean_lr_cm + b.mean_lr_cm) / 2)
    assert pm.grouping_cm == pytest.approx((a.grouping_cm + b.grouping_cm) / 2)
    assert pooled.grouping_cm > pm.grouping_cm   # two separated clusters
    with pytest.raises(ValueError):
        study_average_table(pts, "median")


def test_session_accuracy_sorted_by_date():
    pts = [sp(0.1, 0.0, session_date="2024-02-01"), sp(0.5, 0.0, session_date="2024-01-05"),
           sp(0.3, 0.4, "slap", session_date="2024-01-05")]
    ses = session_accuracy(pts)
    assert [s.date for s in ses] == ["2024-01-05", "2024-02-01"]
    assert ses[0].overall.n == 2
    assert ses[0].overall.mean_radial_cm == pytest.approx(50.0)
    assert [c.shot_type for c in ses[0].cells] == ["wrist", "slap"]
