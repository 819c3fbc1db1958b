"""Model validation against measured impacts (thesis §4.5, §5.2 Tables 3-4, Appendix A).

Model error D = E - M, with E the model's estimated position (ShotPoint.x_m/z_m) and M the measured
one (ShotPoint.measured_x_m/z_m), both relative to the target centre, metres. Negative D means the
model estimate is left of / below the measurement.

- MAE per condition (shot type x target): mean |Dx|, mean |Dz|, mean sqrt(Dx^2 + Dz^2) (Table 3).
- Paired t-tests E vs M in X and Z (scipy.stats.ttest_rel(E, M), so t has the sign of mean D;
  the thesis quotes t with the opposite order, M vs E).
- Bland-Altman per target in X and Z, with M (the gold standard) as the independent variable
  (Krouwer): bias = mean D, SD (ddof=1), limits bias +/- 1.96 SD, and the proportional-bias
  regression D = D_bar + c (M - M_bar) of Appendix A (scipy.stats.linregress; M is centred so the
  intercept equals the bias exactly, eq. 6).
- Handedness: Welch's t-test of D for left- vs right-handed shooters (ttest_ind with
  equal_var=False, Welch-Satterthwaite df). Groups of very different size and spread (say 424 vs
  25 shots) are the rule here, and Student's pooled-variance test is unreliable for them.
  `equal_var=True` gives the thesis' Student's test (df = n_L + n_R - 2, its t(281) for 283 shots).

Small samples give NaN statistics (n < 2 for means/SD/t-tests, n < 3 or constant M for the
regression), never exceptions or warnings.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from puckapp.analysis.accuracy import ShotPoint, group_points, targets_of

LOA_Z = 1.96
AXES: tuple[str, ...] = ("x", "z")
NAN = math.nan


def measured_points(points: Iterable[ShotPoint]) -> list[ShotPoint]:
    """The shots that carry a measured position (both M_x and M_z)."""
    return [p for p in points if p.has_measurement]


def _arrays(points: Sequence[ShotPoint], axis: str) -> tuple[np.ndarray, np.ndarray]:
    """(E, M) along "x" or "z", metres."""
    if axis == "x":
        e = [p.x_m for p in points]
        m = [p.measured_x_m for p in points]
    elif axis == "z":
        e = [p.z_m for p in points]
        m = [p.measured_z_m for p in points]
    else:
        raise ValueError(f"axis must be 'x' or 'z', not {axis!r}")
    return np.asarray(e, dtype=float), np.asarray(m, dtype=float)


def _mean(a: np.ndarray) -> float:
    return float(np.mean(a)) if a.size else NAN


def _sd(a: np.ndarray) -> float:
    return float(np.std(a, ddof=1)) if a.size >= 2 else NAN


@dataclass(frozen=True)
class MaeCell:
    """Table 3: mean absolute model error of one shot type x target (metres)."""

    shot_type: str
    target: str
    n: int
    mae_x_m: float
    mae_z_m: float
    mae_total_m: float          # mean of sqrt(Dx^2 + Dz^2)
    mean_evaluation_y_m: float  # mean distance of the evaluation plane (NaN if not recorded)


@dataclass(frozen=True)
class PairedTTest:
    """Related-samples t-test of E against M along one axis (metres)."""

    label: str
    axis: str
    n: int
    mean_estimated_m: float
    sd_estimated_m: float
    mean_measured_m: float
    sd_measured_m: float
    t: float
    df: int
    p: float


@dataclass(frozen=True)
class BlandAltman:
    """Bland-Altman agreement of E with M along one axis, with M as the x-variable (metres)."""

    label: str                  # target name or "all"
    axis: str
    n: int
    bias_m: float               # mean D
    sd_m: float                 # SD of D (ddof=1)
    loa_lower_m: float          # bias - 1.96 SD
    loa_upper_m: float          # bias + 1.96 SD
    slope: float                # proportional bias c in D = D_bar + c (M - M_bar)
    slope_stderr: float
    slope_p: float
    intercept_m: float          # of D = a + c (M - M_bar); equals bias_m
    r: float
    measured_m: tuple[float, ...]    # M values, for plotting
    difference_m: tuple[float, ...]  # D values, for plotting
    hands: tuple[str, ...] = ()      # each point's shooting hand ("L", "R", ""), for marking


@dataclass(frozen=True)
class HandednessTest:
    """Independent t-test of model error D between left- and right-handed shooters (metres)."""

    axis: str
    n_left: int
    n_right: int
    mean_left_m: float
    sd_left_m: float
    mean_right_m: float
    sd_right_m: float
    t: float                    # positive when mean D of left-handers is larger
    df: float                   # Welch-Satterthwaite (not a whole number), or n_L + n_R - 2
    p: float
    method: str = "Welch's t-test"


@dataclass(frozen=True)
class ValidationSummary:
    """All validation results for a set of shots; empty tuples when nothing was measured."""

    n: int
    mae: tuple[MaeCell, ...]              # per shot type x target (Table 3)
    mae_all: MaeCell                      # all measured shots
    paired: tuple[PairedTTest, ...]       # all shots, then per target, X and Z each
    bland_altman: tuple[BlandAltman, ...]  # per target then "all", X and Z each (Table 4)
    handedness: tuple[HandednessTest, ...]  # X and Z


def mae_cell(points: Sequence[ShotPoint], shot_type: str, target: str) -> MaeCell:
    """Mean absolute error in X, Z and total (planar) of measured points."""
    pts = measured_points(points)
    if not pts:
        return MaeCell(shot_type, target, 0, NAN, NAN, NAN, NAN)
    ex, mx = _arrays(pts, "x")
    ez, mz = _arrays(pts, "z")
    dx, dz = ex - mx, ez - mz
    ys = np.array([p.evaluation_y_m for p in pts if p.evaluation_y_m is not None], dtype=float)
    return MaeCell(shot_type, target, len(pts), float(np.mean(np.abs(dx))),
                   float(np.mean(np.abs(dz))), float(np.mean(np.hypot(dx, dz))), _mean(ys))


def mae_table(points: Iterable[ShotPoint]) -> list[MaeCell]:
    """Table 3: one MaeCell per shot type x target that has measured shots, in table order."""
    out = []
    for (st, tg), sel in group_points(measured_points(points)).items():
        out.append(mae_cell(sel, st, tg))
    return out


def paired_ttest(points: Sequence[ShotPoint], axis: str, label: str = "all") -> PairedTTest:
    """ttest_rel(E, M) along axis; NaN t/p for n < 2 or zero spread of D."""
    pts = measured_points(points)
    e, m = _arrays(pts, axis)
    n = len(pts)
    t = p = NAN
    if n >= 2 and np.std(e - m) > 0:
        res = stats.ttest_rel(e, m)
        t, p = float(res.statistic), float(res.pvalue)
    return PairedTTest(label, axis, n, _mean(e), _sd(e), _mean(m), _sd(m), t, max(n - 1, 0), p)


def bland_altman(points: Sequence[ShotPoint], axis: str, label: str = "all") -> BlandAltman:
    """Bias, SD, 95 % limits of agreement and proportional-bias regression of D on M."""
    pts = measured_points(points)
    e, m = _arrays(pts, axis)
    d = e - m
    n = len(pts)
    bias, sd = _mean(d), _sd(d)
    slope = stderr = p = r = NAN
    intercept = bias
    if n >= 3 and np.ptp(m) > 0:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = stats.linregress(m - m.mean(), d)
        slope, stderr, p, r = (float(res.slope), float(res.stderr), float(res.pvalue),
                               float(res.rvalue))
        intercept = float(res.intercept)
    return BlandAltman(label, axis, n, bias, sd, bias - LOA_Z * sd, bias + LOA_Z * sd,
                       slope, stderr, p, intercept, r,
                       tuple(float(v) for v in m), tuple(float(v) for v in d),
                       tuple(p.handedness for p in pts))


def handedness_ttest(points: Sequence[ShotPoint], axis: str, *, equal_var: bool = False) -> HandednessTest:
    """ttest_ind(D_left, D_right): Welch's by default, Student's with equal_var=True; NaN unless each
    group has n >= 2 and D has some spread."""
    pts = measured_points(points)
    left = [p for p in pts if p.handedness.upper() == "L"]
    right = [p for p in pts if p.handedness.upper() == "R"]
    dl = np.subtract(*_arrays(left, axis)) if left else np.array([])
    dr = np.subtract(*_arrays(right, axis)) if right else np.array([])
    t = p = NAN
    df = float(max(int(dl.size + dr.size) - 2, 0))
    if dl.size >= 2 and dr.size >= 2 and (np.std(dl) > 0 or np.std(dr) > 0):
        res = stats.ttest_ind(dl, dr, equal_var=equal_var)
        t, p = float(res.statistic), float(res.pvalue)
        df = float(res.df)
    elif not equal_var:
        df = NAN
    return HandednessTest(axis, int(dl.size), int(dr.size), _mean(dl), _sd(dl), _mean(dr),
                          _sd(dr), t, df, p, "Student's t-test" if equal_var else "Welch's t-test")


def validate(points: Iterable[ShotPoint]) -> ValidationSummary:
    """Every §5.2 / Appendix A statistic over the measured shots among points."""
    pts = measured_points(points)
    if not pts:
        return ValidationSummary(0, (), mae_cell([], "all", "all"), (), (), ())
    targets = targets_of(pts)
    paired = [paired_ttest(pts, ax, "all") for ax in AXES]
    ba: list[BlandAltman] = []
    for tg in targets:
        sel = [p for p in pts if p.target == tg]
        paired += [paired_ttest(sel, ax, tg) for ax in AXES]
        ba += [bland_altman(sel, ax, tg) for ax in AXES]
    ba += [bland_altman(pts, ax, "all") for ax in AXES]
    return ValidationSummary(
        n=len(pts),
        mae=tuple(mae_table(pts)),
        mae_all=mae_cell(pts, "all", "all"),
        paired=tuple(paired),
        bland_altman=tuple(ba),
        handedness=tuple(handedness_ttest(pts, ax) for ax in AXES),
    )


# ----------------------------------------------------------------------------- position accuracy

# Thesis Table 3: mean absolute total error (cm) of the model against the measured position.
THESIS_MAE_TOTAL_CM: dict[tuple[str, str], float] = {
    ("wrist", "near"): 3.80, ("wrist", "far"): 8.86, ("slap", "near"): 4.58, ("slap", "far"): 7.63}
NEAR_FAR_SPLIT_M = 8.0    # a target plane closer than this counts as the thesis's near target
MIN_VALIDATION = 3        # measured shots a group needs before its own MAE stands for it


@dataclass(frozen=True)
class PositionAccuracy:
    """How well one shot type x target's positions are known: the validated model error of the
    report's sessions (the MAE of their measured shots) or, without those, the thesis's MAE."""

    shot_type: str
    target: str
    error_cm: float
    source: str          # "validated" (this report's sessions) | "thesis" (Table 3)
    n_validation: int    # measured shots behind a validated value (0 for the thesis's)
    distance: str        # "near" | "far": the thesis condition used for a thesis value


def distance_class(p: ShotPoint) -> str:
    """'near' or 'far' as in the thesis: the target's name when it says, else its plane's distance
    (unknown counts as far, the larger error)."""
    name = p.target.strip().lower()
    if name in ("near", "far"):
        return name
    if p.plane_y_m is not None and math.isfinite(p.plane_y_m):
        return "near" if p.plane_y_m < NEAR_FAR_SPLIT_M else "far"
    return "far"


def position_accuracy(points: Iterable[ShotPoint], validation_points: Iterable[ShotPoint]
                      ) -> dict[tuple[str, str], PositionAccuracy]:
    """Per shot type x target of points: the validated MAE of validation_points' measured shots of
    that group (at least MIN_VALIDATION), else the thesis's Table 3 MAE for that type and distance."""
    val = group_points(measured_points(validation_points))
    out: dict[tuple[str, str], PositionAccuracy] = {}
    for (st, tg), sel in group_points(points).items():
        d = distance_class(sel[0])
        v = val.get((st, tg), [])
        if len(v) >= MIN_VALIDATION:
            out[(st, tg)] = PositionAccuracy(st, tg, 100.0 * mae_cell(v, st, tg).mae_total_m, "validated",
                                             len(v), d)
        else:
            thesis = THESIS_MAE_TOTAL_CM.get((st, d), max(THESIS_MAE_TOTAL_CM.values()))
            out[(st, tg)] = PositionAccuracy(st, tg, thesis, "thesis", 0, d)
    return out


def on_the_edge(p: ShotPoint, error_cm: float) -> bool:
    """True when the shot's on-target call would change within error_cm: it lands within that of
    the target's edge."""
    return abs(100.0 * p.radial_m - 50.0 * p.target_diameter_m) <= error_cm
