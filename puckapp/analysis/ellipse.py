"""The dispersion ellipse of a group of shots: where a player's shots of one kind land, as an ellipse.

From the sample covariance of the impacts (x right, z up, relative to the target centre): its
eigen-decomposition gives the axes' directions, and the semi-axes are k * sqrt(eigenvalue), with
k from the chi-square distribution with 2 degrees of freedom so that, for normally scattered shots,
`coverage` of them (default 95 %) fall inside.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from puckapp.analysis.accuracy import ShotPoint

DEFAULT_COVERAGE = 0.95


@dataclass(frozen=True)
class DispersionEllipse:
    """Centre, semi-axes and orientation of a group's dispersion ellipse (cm, degrees from +x toward +z)."""

    n: int
    centre_x_cm: float
    centre_z_cm: float
    semi_major_cm: float
    semi_minor_cm: float
    angle_deg: float
    coverage: float

    @property
    def area_cm2(self) -> float:
        return math.pi * self.semi_major_cm * self.semi_minor_cm

    def outline(self, n: int = 64) -> list[tuple[float, float]]:
        """n + 1 points (x, z) in cm around the ellipse, the first repeated last."""
        t = np.linspace(0.0, 2.0 * math.pi, n + 1)
        a = math.radians(self.angle_deg)
        u = self.semi_major_cm * np.cos(t)
        v = self.semi_minor_cm * np.sin(t)
        x = self.centre_x_cm + u * math.cos(a) - v * math.sin(a)
        z = self.centre_z_cm + u * math.sin(a) + v * math.cos(a)
        return [(float(p), float(q)) for p, q in zip(x, z)]

    def to_json(self) -> dict:
        return {"n": self.n, "centre_x_cm": self.centre_x_cm, "centre_z_cm": self.centre_z_cm,
                "semi_major_cm": self.semi_major_cm, "semi_minor_cm": self.semi_minor_cm,
                "angle_deg": self.angle_deg, "coverage": self.coverage, "area_cm2": self.area_cm2}


def dispersion_ellipse(points: Sequence[ShotPoint], coverage: float = DEFAULT_COVERAGE) -> DispersionEllipse | None:
    """The coverage ellipse of the points' impacts; None below three shots (no spread to speak of)."""
    if not 0.0 < coverage < 1.0:
        raise ValueError(f"coverage must be between 0 and 1, got {coverage!r}")
    if len(points) < 3:
        return None
    xz = 100.0 * np.array([(p.x_m, p.z_m) for p in points], dtype=float)
    cov = np.cov(xz, rowvar=False, ddof=1)
    vals, vecs = np.linalg.eigh(cov)          # ascending eigenvalues
    vals = np.clip(vals, 0.0, None)
    k = math.sqrt(float(stats.chi2.ppf(coverage, df=2)))
    major = vecs[:, 1]
    angle = math.degrees(math.atan2(float(major[1]), float(major[0])))
    angle = (angle + 90.0) % 180.0 - 90.0     # the same axis either way round: keep (-90, 90]
    centre = xz.mean(axis=0)
    return DispersionEllipse(len(points), float(centre[0]), float(centre[1]), k * math.sqrt(float(vals[1])),
                             k * math.sqrt(float(vals[0])), angle, coverage)
