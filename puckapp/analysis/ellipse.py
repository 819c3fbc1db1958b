"""The dispersion ellipse of a group of shots: where a player's shots of one kind land, as an ellipse.

From the sample covariance (n - 1) of the impacts (x right, z up, relative to the target centre,
cm): its eigen-decomposition gives the axes' directions and the SD along them; the k sigma ellipse
has semi-axes k * SD (for normal scatter 39 % of the shots fall inside 1 sigma, 86 % inside 2).

The report's analysis layer (puckapp.analysis.spread.shot_type_ellipses, issue 18) computes the same
ellipse for the PDF; `shot_type_ellipses` here uses it when it is there, so the display and the
report draw one ellipse, and this module's own computation only stands in until then.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from puckapp.analysis.accuracy import SHOT_TYPE_ORDER, ShotPoint, order_names


@dataclass(frozen=True)
class DispersionEllipse:
    """Centre, SD along the axes and orientation of a group's dispersion (cm; degrees from +x toward +z,
    in (-90, 90])."""

    n: int
    centre_x_cm: float
    centre_z_cm: float
    sd_major_cm: float
    sd_minor_cm: float
    angle_deg: float

    def outline(self, k: float = 1.0, n: int = 64) -> list[tuple[float, float]]:
        """n + 1 points (x, z) in cm around the k sigma ellipse, the first repeated last."""
        t = np.linspace(0.0, 2.0 * math.pi, n + 1)
        a = math.radians(self.angle_deg)
        u = k * self.sd_major_cm * np.cos(t)
        v = k * self.sd_minor_cm * np.sin(t)
        x = self.centre_x_cm + u * math.cos(a) - v * math.sin(a)
        z = self.centre_z_cm + u * math.sin(a) + v * math.cos(a)
        return [(float(p), float(q)) for p, q in zip(x, z)]

    def to_json(self) -> dict:
        return {"n": self.n, "centre_x_cm": self.centre_x_cm, "centre_z_cm": self.centre_z_cm,
                "sd_major_cm": self.sd_major_cm, "sd_minor_cm": self.sd_minor_cm, "angle_deg": self.angle_deg}


def dispersion_ellipse(x_cm: Sequence[float], z_cm: Sequence[float]) -> DispersionEllipse | None:
    """The dispersion ellipse of positions (cm); None below three shots (a covariance of two is a line)."""
    x = np.asarray(x_cm, dtype=float)
    z = np.asarray(z_cm, dtype=float)
    if x.size < 3 or x.size != z.size:
        return None
    vals, vecs = np.linalg.eigh(np.cov(np.stack([x, z]), ddof=1))   # ascending eigenvalues
    vals = np.clip(vals, 0.0, None)
    major = vecs[:, 1]
    angle = math.degrees(math.atan2(float(major[1]), float(major[0])))
    if angle <= -90.0:
        angle += 180.0
    elif angle > 90.0:
        angle -= 180.0
    return DispersionEllipse(int(x.size), float(x.mean()), float(z.mean()), math.sqrt(float(vals[1])),
                             math.sqrt(float(vals[0])), angle)


def shot_type_ellipses(points: Sequence[ShotPoint], target: str | None = None) -> dict:
    """Shot type -> dispersion ellipse of its points (at one target, or all), wrist before slap; types
    with fewer than three shots left out. The report's function when the analysis layer has it."""
    try:
        from puckapp.analysis.spread import shot_type_ellipses as report_ellipses  # type: ignore[attr-defined]
    except ImportError:
        report_ellipses = None
    if report_ellipses is not None:
        return report_ellipses(points, target)
    sel = [p for p in points if target is None or p.target == target]
    out: dict[str, DispersionEllipse] = {}
    for st in order_names([p.shot_type for p in sel], SHOT_TYPE_ORDER):
        g = [p for p in sel if p.shot_type == st]
        e = dispersion_ellipse([100.0 * p.x_m for p in g], [100.0 * p.z_m for p in g])
        if e is not None:
            out[st] = e
    return out
