"""Minimum enclosing circle against brute force over all pair and triple circles."""

from itertools import combinations

import numpy as np
import pytest

from puckapp.analysis.geometry import minimum_enclosing_circle


def _circumcircle(a, b, c):
    ax, ay = a
    bx, by = b
    cx, cy = c
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if abs(d) < 1e-12:
        return None
    ux = ((ax**2 + ay**2) * (by - cy) + (bx**2 + by**2) * (cy - ay) + (cx**2 + cy**2) * (ay - by)) / d
    uy = ((ax**2 + ay**2) * (cx - bx) + (bx**2 + by**2) * (ax - cx) + (cx**2 + cy**2) * (bx - ax)) / d
    return ux, uy, float(np.hypot(ax - ux, ay - uy))


def brute_force_radius(pts: np.ndarray) -> float:
    """Smallest radius among pair-diameter and triple circumcircles that contain every point."""
    cands = []
    for a, b in combinations(pts, 2):
        c = (a + b) / 2
        cands.append((c[0], c[1], float(np.hypot(*(a - c)))))
    for a, b, c in combinations(pts, 3):
        cc = _circumcircle(a, b, c)
        if cc is not None:
            cands.append(cc)
    best = np.inf
    for cx, cy, r in cands:
        if np.all(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) <= r * (1 + 1e-9) + 1e-12):
            best = min(best, r)
    return best


@pytest.mark.parametrize("seed", range(25))
def test_matches_brute_force_on_random_sets(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 14))
    kind = seed % 3
    if kind == 0:
        pts = rng.normal(0, 0.4, (n, 2))
    elif kind == 1:
        pts = rng.uniform(-1, 1, (n, 2)) * [1.0, 0.05]   # elongated
    else:
        pts = np.round(rng.uniform(-3, 3, (n, 2)))        # lattice: duplicates, collinear triples
    c = minimum_enclosing_circle(pts)
    d = np.hypot(pts[:, 0] - c.cx, pts[:, 1] - c.cy)
    assert np.all(d <= c.r * (1 + 1e-9) + 1e-12)
    if len(np.unique(pts, axis=0)) >= 2:
        assert c.r == pytest.approx(brute_force_radius(pts), rel=1e-9, abs=1e-12)


def test_known_shapes():
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2], [1, 1]], float)
    c = minimum_enclosing_circle(square)
    assert (c.cx, c.cy) == pytest.approx((1, 1))
    assert c.diameter == pytest.approx(2 * np.sqrt(2))
    # Obtuse triangle: the circle is on the long side, not the circumcircle.
    tri = np.array([[0, 0], [10, 0], [5, 1]], float)
    assert minimum_enclosing_circle(tri).diameter == pytest.approx(10)
    # Equilateral triangle of side s: R = s / sqrt(3).
    eq = np.array([[0, 0], [1, 0], [0.5, np.sqrt(3) / 2]])
    assert minimum_enclosing_circle(eq).r == pytest.approx(1 / np.sqrt(3))
    # Collinear points.
    line = np.array([[0, 0], [1, 1], [3, 3], [2, 2]], float)
    assert minimum_enclosing_circle(line).diameter == pytest.approx(3 * np.sqrt(2))


def test_degenerate_inputs():
    assert minimum_enclosing_circle([[0.3, -0.2]]).r == 0.0
    assert minimum_enclosing_circle([[1, 1], [1, 1], [1, 1]]).r == 0.0
    with pytest.raises(ValueError):
        minimum_enclosing_circle(np.empty((0, 2)))
    with pytest.raises(ValueError):
        minimum_enclosing_circle([[0, np.nan], [1, 1]])


def test_large_set_is_fast_and_contains_all():
    rng = np.random.default_rng(7)
    pts = rng.normal(0, 0.5, (2000, 2))
    c = minimum_enclosing_circle(pts)
    assert np.max(np.hypot(pts[:, 0] - c.cx, pts[:, 1] - c.cy)) <= c.r * (1 + 1e-9)
    # At least two points lie on the boundary of a minimum enclosing circle.
    on = np.isclose(np.hypot(pts[:, 0] - c.cx, pts[:, 1] - c.cy), c.r, rtol=1e-9)
    assert on.sum() >= 2
