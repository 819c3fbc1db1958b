"""Per-shot uncertainty beside the group's dispersion, and the model error in units of it.

Each analysed shot carries the 1 sigma ellipse of its predicted impact (sigma_x, sigma_z, corr: the
capture's own marker noise carried through the launch fit and the flight). These pure functions say
how that compares with how far a player's shots scatter (is the spread the shooting or the
measurement?) and, for validation shots, how the model error D = E - M compares with it (is the
model's own error above the noise floor?).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from puckapp.analysis.accuracy import SHOT_TYPE_ORDER, ShotPoint, order_names, targets_of


@dataclass(frozen=True)
class Dispersion:
    """One group of shots (a shot type at a target, or all): scatter and the shots' own uncertainty, cm."""

    shot_type: str
    target: str
    n: int
    n_sigma: int               # shots that carry a 1 sigma ellipse
    sd_x_cm: float             # the group's scatter (sample SD), nan below two shots
    sd_z_cm: float
    sigma_x_cm: float          # median per-shot 1 sigma, nan without any
    sigma_z_cm: float
    sigma_max_cm: float        # the largest per-shot sigma of either axis

    @property
    def measurement_share_pct(self) -> float:
        """The part of the group's variance the measurement alone would explain, %."""
        var = self.sd_x_cm ** 2 + self.sd_z_cm ** 2
        if not (math.isfinite(var) and var > 0 and math.isfinite(self.sigma_x_cm)):
            return math.nan
        return 100.0 * (self.sigma_x_cm ** 2 + self.sigma_z_cm ** 2) / var


def median_sigma_cm(points: Sequence[ShotPoint]) -> tuple[float, float] | None:
    """Median 1 sigma (x, z) in cm of the points that carry one, or None."""
    sel = [p for p in points if p.has_sigma]
    if not sel:
        return None
    return (100.0 * float(np.median([p.sigma_x_m for p in sel])),
            100.0 * float(np.median([p.sigma_z_m for p in sel])))


def dispersion(points: Sequence[ShotPoint], shot_type: str = "all", target: str = "all") -> Dispersion:
    sel = [p for p in points if (shot_type == "all" or p.shot_type == shot_type)
           and (target == "all" or p.target == target)]
    n = len(sel)
    x = 100.0 * np.array([p.x_m for p in sel])
    z = 100.0 * np.array([p.z_m for p in sel])
    sd_x = float(np.std(x, ddof=1)) if n >= 2 else math.nan
    sd_z = float(np.std(z, ddof=1)) if n >= 2 else math.nan
    med = median_sigma_cm(sel)
    with_s = [p for p in sel if p.has_sigma]
    big = max((100.0 * max(p.sigma_x_m, p.sigma_z_m) for p in with_s), default=math.nan)
    return Dispersion(shot_type, target, n, len(with_s), sd_x, sd_z,
                      med[0] if med else math.nan, med[1] if med else math.nan, big)


def dispersion_table(points: Sequence[ShotPoint]) -> list[Dispersion]:
    """One row per shot type and target that has shots (wrist before slap), then all shots together
    when there is more than one group."""
    types = order_names([p.shot_type for p in points], SHOT_TYPE_ORDER)
    rows = [dispersion(points, st, t) for st in types for t in targets_of(points)
            if any(p.shot_type == st and p.target == t for p in points)]
    if len(rows) > 1:
        rows.append(dispersion(points))
    return rows


@dataclass(frozen=True)
class NormalisedErrors:
    """The model error D = E - M of validation shots in units of each shot's own 1 sigma.

    If the model had no error of its own (and M none), D / sigma would have an RMS near 1 on each axis
    and the squared Mahalanobis distance d^2 = D' S^-1 D would follow chi-square(2), so about 39 % of
    the shots would lie within their 1 sigma ellipse and 86 % within 2 sigma.
    """

    n: int
    rms_x: float
    rms_z: float
    within_1sigma_pct: float
    within_2sigma_pct: float
    d_x_cm: tuple[float, ...]      # D per shot, cm
    d_z_cm: tuple[float, ...]
    sigma_x_cm: tuple[float, ...]
    sigma_z_cm: tuple[float, ...]
    corr: tuple[float, ...]
    shot_types: tuple[str, ...]
    max_ratio: float = math.nan    # the largest single |D| / sigma of any shot on either axis
    hands: tuple[str, ...] = ()    # each shot's shooting hand ("L", "R", "")


def normalised_errors(points: Sequence[ShotPoint]) -> NormalisedErrors:
    sel = [p for p in points if p.has_measurement and p.has_sigma]
    dx = np.array([100.0 * (p.x_m - p.measured_x_m) for p in sel])
    dz = np.array([100.0 * (p.z_m - p.measured_z_m) for p in sel])
    sx = np.array([100.0 * p.sigma_x_m for p in sel])
    sz = np.array([100.0 * p.sigma_z_m for p in sel])
    rho = np.clip(np.array([p.sigma_corr if p.sigma_corr is not None else 0.0 for p in sel]), -0.99, 0.99)
    if not sel:
        nan = math.nan
        return NormalisedErrors(0, nan, nan, nan, nan, (), (), (), (), (), ())
    ux, uz = dx / sx, dz / sz
    d2 = (ux ** 2 - 2 * rho * ux * uz + uz ** 2) / (1 - rho ** 2)
    return NormalisedErrors(
        len(sel), float(np.sqrt(np.mean(ux ** 2))), float(np.sqrt(np.mean(uz ** 2))),
        100.0 * float(np.mean(d2 <= 1.0)), 100.0 * float(np.mean(d2 <= 4.0)),
        tuple(map(float, dx)), tuple(map(float, dz)), tuple(map(float, sx)), tuple(map(float, sz)),
        tuple(map(float, rho)), tuple(p.shot_type for p in sel),
        max_ratio=float(np.max(np.maximum(np.abs(ux), np.abs(uz)))),
        hands=tuple(p.handedness for p in sel))


def ellipse_xy(cx: float, cz: float, sx: float, sz: float, corr: float, k: float = 1.0,
               n: int = 48) -> list[tuple[float, float]]:
    """Points of the k sigma ellipse of a 2-D normal (sigma sx, sz, correlation corr) around (cx, cz)."""
    c = max(-0.999, min(0.999, float(corr)))
    cov = np.array([[sx * sx, c * sx * sz], [c * sx * sz, sz * sz]])
    vals, vecs = np.linalg.eigh(cov)
    vals = np.clip(vals, 0.0, None)
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    unit = np.stack([np.cos(t), np.sin(t)])
    pts = vecs @ (np.sqrt(vals)[:, None] * unit) * k
    return [(cx + float(a), cz + float(b)) for a, b in zip(pts[0], pts[1])]


@dataclass(frozen=True)
class DispersionEllipse:
    """The dispersion ellipse of a group of shots on the target face, from their sample covariance (cm).

    sd_major_cm / sd_minor_cm: the square roots of the covariance's eigenvalues (the SD along the
    ellipse's axes); angle_deg: the major axis from +x (right) toward +z (up), in (-90, 90]. The
    k sigma ellipse has semi-axes k * sd; for normal scatter about 39 % of the shots fall inside
    1 sigma and 86 % inside 2 sigma.
    """

    n: int
    centre_x_cm: float
    centre_z_cm: float
    sd_major_cm: float
    sd_minor_cm: float
    angle_deg: float

    def outline(self, k: float = 1.0, n: int = 64) -> list[tuple[float, float]]:
        """Points (x, z) of the k sigma ellipse, cm."""
        a = math.radians(self.angle_deg)
        t = np.linspace(0.0, 2 * math.pi, n + 1)
        u, v = k * self.sd_major_cm * np.cos(t), k * self.sd_minor_cm * np.sin(t)
        x = self.centre_x_cm + u * math.cos(a) - v * math.sin(a)
        z = self.centre_z_cm + u * math.sin(a) + v * math.cos(a)
        return [(float(p), float(q)) for p, q in zip(x, z)]

    def to_json(self) -> dict:
        return {"n": self.n, "centre_x_cm": self.centre_x_cm, "centre_z_cm": self.centre_z_cm,
                "sd_major_cm": self.sd_major_cm, "sd_minor_cm": self.sd_minor_cm,
                "angle_deg": self.angle_deg}


def dispersion_ellipse(x_cm: Sequence[float], z_cm: Sequence[float]) -> DispersionEllipse | None:
    """The 1 sigma dispersion ellipse of positions (x, z) in cm from their sample covariance
    (n - 1), by its eigen-decomposition; None below three shots (a covariance of two is a line)."""
    x = np.asarray(x_cm, dtype=float)
    z = np.asarray(z_cm, dtype=float)
    if x.size < 3 or x.size != z.size:
        return None
    vals, vecs = np.linalg.eigh(np.cov(np.stack([x, z]), ddof=1))
    vals = np.clip(vals, 0.0, None)
    major = vecs[:, 1]
    angle = math.degrees(math.atan2(major[1], major[0]))
    if angle <= -90.0:
        angle += 180.0
    elif angle > 90.0:
        angle -= 180.0
    return DispersionEllipse(int(x.size), float(x.mean()), float(z.mean()), float(math.sqrt(vals[1])),
                             float(math.sqrt(vals[0])), float(angle))


def shot_type_ellipses(points: Sequence[ShotPoint], target: str | None = None
                       ) -> dict[str, DispersionEllipse]:
    """The dispersion ellipse of each shot type (at one target, or all targets: positions from each
    shot's own target centre), wrist before slap; types with fewer than three shots are left out."""
    sel = [p for p in points if target is None or p.target == target]
    out: dict[str, DispersionEllipse] = {}
    for st in order_names([p.shot_type for p in sel], SHOT_TYPE_ORDER):
        g = [p for p in sel if p.shot_type == st]
        e = dispersion_ellipse([100.0 * p.x_m for p in g], [100.0 * p.z_m for p in g])
        if e is not None:
            out[st] = e
    return out
