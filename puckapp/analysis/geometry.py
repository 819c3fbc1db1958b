"""Exact minimum enclosing circle of a planar point set (Welzl's randomized incremental algorithm).

Used for the thesis' "grouping size": the diameter of the smallest circle that contains all shots
(Appendix B). Exact, not a bounding box: expected O(n) with a fixed-seed shuffle, so results are
deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Relative tolerance for "point lies inside the circle" (guards round-off on boundary points).
_REL_EPS = 1e-12


@dataclass(frozen=True)
class Circle:
    """A circle in the plane: centre (cx, cy) and radius r (same units as the input points)."""

    cx: float
    cy: float
    r: float

    @property
    def diameter(self) -> float:
        return 2.0 * self.r


def _contains(c: tuple[float, float, float], p, scale: float) -> bool:
    return math.hypot(p[0] - c[0], p[1] - c[1]) <= c[2] + _REL_EPS * scale


def _circle_two(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    cx, cy = (a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0
    return cx, cy, float(np.hypot(a[0] - cx, a[1] - cy))


def _circle_three(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[float, float, float]:
    """Circumcircle of a, b, c; for (nearly) collinear points, the circle on the farthest pair."""
    bx, by = b[0] - a[0], b[1] - a[1]
    cx, cy = c[0] - a[0], c[1] - a[1]
    d = 2.0 * (bx * cy - by * cx)
    span = max(bx * bx + by * by, cx * cx + cy * cy)
    if abs(d) <= 1e-14 * span or span == 0.0:
        pairs = [(a, b), (a, c), (b, c)]
        return max((_circle_two(p, q) for p, q in pairs), key=lambda t: t[2])
    b2, c2 = bx * bx + by * by, cx * cx + cy * cy
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    return float(a[0] + ux), float(a[1] + uy), float(np.hypot(ux, uy))


def minimum_enclosing_circle(points: np.ndarray | list, seed: int = 0) -> Circle:
    """Smallest circle containing all (x, y) points; one point gives radius 0.

    Raises ValueError for an empty set or non-finite coordinates.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        raise ValueError("minimum_enclosing_circle needs at least one point")
    if not np.all(np.isfinite(pts)):
        raise ValueError("minimum_enclosing_circle needs finite coordinates")
    pts = np.unique(pts, axis=0)
    if len(pts) == 1:
        return Circle(float(pts[0, 0]), float(pts[0, 1]), 0.0)
    arr = pts[np.random.default_rng(seed).permutation(len(pts))]
    scale = float(np.max(np.abs(arr))) or 1.0
    pts = arr.tolist()   # plain floats: the loops below run ten times faster than on numpy rows

    c = _circle_two(pts[0], pts[1])
    for i in range(2, len(pts)):
        if _contains(c, pts[i], scale):
            continue
        # pts[i] is on the boundary of the MEC of pts[:i+1].
        c = _circle_two(pts[0], pts[i])
        for j in range(1, i):
            if _contains(c, pts[j], scale):
                continue
            # pts[i] and pts[j] on the boundary.
            c = _circle_two(pts[i], pts[j])
            for k in range(j):
                if not _contains(c, pts[k], scale):
                    c = _circle_three(pts[i], pts[j], pts[k])
    return Circle(float(c[0]), float(c[1]), float(c[2]))
