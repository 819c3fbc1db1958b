"""The coach's figures beside Appendix B: thesis Table 2's launch figures per shot type, speed against
accuracy, the first against the last shots of each session, and progress per shot type.

Pure functions over ShotPoints (SI in, the units people read out: m/s, rev/s, degrees, cm, %).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from puckapp.analysis.accuracy import SHOT_TYPE_ORDER, ShotPoint, order_names
from puckapp.physics.puck import Puck

PUCK_RADIUS_M = Puck.radius


def _mean_sd(values: Sequence[float]) -> tuple[float, float]:
    a = np.array([v for v in values if math.isfinite(v)], dtype=float)
    if a.size == 0:
        return math.nan, math.nan
    return float(a.mean()), float(a.std(ddof=1)) if a.size >= 2 else math.nan


def advance_ratio(p: ShotPoint) -> float:
    """Rim speed over flight speed, 2 pi r spin / V (thesis Table 2); nan without spin or speed."""
    if not (math.isfinite(p.spin_rps) and math.isfinite(p.speed_mps) and p.speed_mps > 0):
        return math.nan
    return 2.0 * math.pi * PUCK_RADIUS_M * abs(p.spin_rps) / p.speed_mps


@dataclass(frozen=True)
class LaunchRow:
    """Thesis Table 2 for one shot type (or "all"): mean and SD of each launch figure."""

    shot_type: str
    n: int
    speed_mps: tuple[float, float]
    spin_rps: tuple[float, float]
    advance_ratio: tuple[float, float]
    aoa_deg: tuple[float, float]


def launch_row(points: Sequence[ShotPoint], shot_type: str = "all") -> LaunchRow:
    sel = [p for p in points if shot_type == "all" or p.shot_type == shot_type]
    return LaunchRow(shot_type, len(sel), _mean_sd([p.speed_mps for p in sel]),
                     _mean_sd([abs(p.spin_rps) for p in sel]), _mean_sd([advance_ratio(p) for p in sel]),
                     _mean_sd([p.aoa_deg for p in sel]))


def launch_table(points: Sequence[ShotPoint]) -> list[LaunchRow]:
    """One row per shot type (wrist before slap), then all shots when there are two types or more."""
    types = order_names([p.shot_type for p in points], SHOT_TYPE_ORDER)
    rows = [launch_row(points, t) for t in types]
    return rows + [launch_row(points)] if len(rows) > 1 else rows


@dataclass(frozen=True)
class SpeedAccuracy:
    """Does a faster shot land farther from the centre? Pearson's r of speed and distance, its p."""

    n: int
    r: float
    p: float
    slope_cm_per_mps: float


def speed_accuracy(points: Sequence[ShotPoint]) -> SpeedAccuracy:
    sel = [p for p in points if math.isfinite(p.speed_mps)]
    if len(sel) < 3:
        return SpeedAccuracy(len(sel), math.nan, math.nan, math.nan)
    v = np.array([p.speed_mps for p in sel])
    d = np.array([100.0 * p.radial_m for p in sel])
    if np.ptp(v) == 0 or np.ptp(d) == 0:
        return SpeedAccuracy(len(sel), math.nan, math.nan, math.nan)
    res = stats.linregress(v, d)
    return SpeedAccuracy(len(sel), float(res.rvalue), float(res.pvalue), float(res.slope))


@dataclass(frozen=True)
class Half:
    n: int
    on_target_pct: float
    mean_radial_cm: float


@dataclass(frozen=True)
class FirstLast:
    """The first half of each session's shots (in the order they were taken) against the last half."""

    first: Half
    last: Half
    p_on_target: float     # Fisher's exact test
    p_distance: float      # Welch's t-test


def _half(sel: Sequence[ShotPoint]) -> Half:
    if not sel:
        return Half(0, math.nan, math.nan)
    return Half(len(sel), 100.0 * sum(p.on_target for p in sel) / len(sel),
                float(np.mean([100.0 * p.radial_m for p in sel])))


def first_last(points: Sequence[ShotPoint]) -> FirstLast | None:
    """Split every session's shots (points in the order taken) into a first and a last half (an odd
    middle shot left out), pooled over sessions; None below four shots."""
    by_session: dict[str, list[ShotPoint]] = {}
    for p in points:
        by_session.setdefault(f"{p.session_date}/{p.session_id}", []).append(p)
    first, last = [], []
    for sel in by_session.values():
        h = len(sel) // 2
        first += sel[:h]
        last += sel[len(sel) - h:]
    if len(first) < 2:
        return None
    k0, k1 = sum(p.on_target for p in first), sum(p.on_target for p in last)
    p_on = float(stats.fisher_exact([[k0, len(first) - k0], [k1, len(last) - k1]])[1])
    r0, r1 = [p.radial_m for p in first], [p.radial_m for p in last]
    p_r = (float(stats.ttest_ind(r0, r1, equal_var=False).pvalue)
           if (np.ptp(r0) > 0 or np.ptp(r1) > 0) else math.nan)
    return FirstLast(_half(first), _half(last), p_on, p_r)


@dataclass(frozen=True)
class TypeProgress:
    """One session's shots of one shot type: on target, mean distance, and spread (RMS of the SDs)."""

    date: str
    shot_type: str
    n: int
    on_target_pct: float
    mean_radial_cm: float
    spread_cm: float        # sqrt((SD_x^2 + SD_z^2) / 2), n - 1; nan below two shots


def progress_by_type(points: Sequence[ShotPoint]) -> list[TypeProgress]:
    """Per session date (oldest first) and shot type (wrist before slap)."""
    out = []
    types = order_names([p.shot_type for p in points], SHOT_TYPE_ORDER)
    for d in sorted({p.session_date for p in points}):
        for t in types:
            sel = [p for p in points if p.session_date == d and p.shot_type == t]
            if not sel:
                continue
            x = np.array([100.0 * p.x_m for p in sel])
            z = np.array([100.0 * p.z_m for p in sel])
            spread = (math.sqrt((np.var(x, ddof=1) + np.var(z, ddof=1)) / 2.0) if len(sel) >= 2
                      else math.nan)
            out.append(TypeProgress(d, t, len(sel), 100.0 * float(np.mean([p.on_target for p in sel])),
                                    float(np.mean(np.hypot(x, z))), float(spread)))
    return out
