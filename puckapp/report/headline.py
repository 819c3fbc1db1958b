"""The report's headline in plain words: on target, the typical miss, grouping, spread, change.

Pure functions over ShotPoints; the PDF lays the lines out. Numbers are rounded half up for display.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from puckapp.analysis.accuracy import ShotPoint, accuracy_table, grouping_size_m, quadrant_counts
from puckapp.report.text import fmt, nice_date, plural

CENTRED_CM = 3.0     # a mean offset smaller than this is "centred"
SMALL_N = 10         # fewer shots than this: say the comparison is rough


@dataclass(frozen=True)
class Summary:
    """All shots of one scope together (cm, %)."""

    n: int
    n_on: int
    on_target_pct: float
    mean_x_cm: float
    mean_z_cm: float
    mean_radial_cm: float
    sd_x_cm: float
    sd_z_cm: float
    rms_radial_cm: float
    grouping_cm: float
    miss_x_cm: float          # mean position of the off-target shots
    miss_z_cm: float
    miss_radial_cm: float     # their mean distance from the centre
    n_missed_net: int


def summarise(points: Sequence[ShotPoint]) -> Summary:
    """The headline figures of points (all targets together, each relative to its own centre)."""
    n = len(points)
    if n == 0:
        nan = math.nan
        return Summary(0, 0, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, 0)
    x = 100.0 * np.array([p.x_m for p in points])
    z = 100.0 * np.array([p.z_m for p in points])
    on = np.array([p.on_target for p in points])
    miss = ~on
    sd = (lambda a: float(np.std(a, ddof=1))) if n >= 2 else (lambda a: math.nan)
    return Summary(
        n=n, n_on=int(on.sum()), on_target_pct=100.0 * float(on.mean()),
        mean_x_cm=float(x.mean()), mean_z_cm=float(z.mean()),
        mean_radial_cm=float(np.hypot(x, z).mean()), sd_x_cm=sd(x), sd_z_cm=sd(z),
        rms_radial_cm=float(np.sqrt(np.mean(x * x + z * z))),
        grouping_cm=100.0 * grouping_size_m(points),
        miss_x_cm=float(x[miss].mean()) if miss.any() else math.nan,
        miss_z_cm=float(z[miss].mean()) if miss.any() else math.nan,
        miss_radial_cm=float(np.hypot(x[miss], z[miss]).mean()) if miss.any() else math.nan,
        n_missed_net=quadrant_counts(points)["missed_net"])


def direction(x_cm: float, z_cm: float) -> str:
    """'high and to the left', 'low', 'to the right' ... or 'centred' for a small offset."""
    if not (math.isfinite(x_cm) and math.isfinite(z_cm)) or math.hypot(x_cm, z_cm) < CENTRED_CM:
        return "centred"
    angle = math.degrees(math.atan2(z_cm, x_cm)) % 360.0
    names = ("to the right", "high and to the right", "high", "high and to the left",
             "to the left", "low and to the left", "low", "low and to the right")
    return names[int(((angle + 22.5) % 360.0) // 45.0)]


def offset_words(x_cm: float, z_cm: float) -> str:
    """'13 cm high and 8 cm left of centre' (each part only when it is at least 0.5 cm)."""
    parts = []
    if abs(z_cm) >= 0.5:
        parts.append(f"{fmt(abs(z_cm), 0)} cm {'high' if z_cm > 0 else 'low'}")
    if abs(x_cm) >= 0.5:
        parts.append(f"{fmt(abs(x_cm), 0)} cm {'right' if x_cm > 0 else 'left'}")
    return (" and ".join(parts) + " of centre") if parts else "on the centre"


@dataclass(frozen=True)
class Change:
    """The latest session of the scope against the player's session before it."""

    previous_date: str
    previous: Summary
    current_date: str
    current: Summary


def previous_change(scope_points: Sequence[ShotPoint], history: Sequence[ShotPoint]
                    ) -> Change | None:
    """Latest session in scope_points against the latest earlier session in history (or None)."""
    dates = sorted({p.session_date for p in scope_points if p.session_date})
    if not dates:
        return None
    latest = dates[-1]
    earlier = sorted({p.session_date for p in history if p.session_date and p.session_date < latest})
    if not earlier:
        return None
    prev = earlier[-1]
    return Change(prev, summarise([p for p in history if p.session_date == prev]), latest,
                  summarise([p for p in scope_points if p.session_date == latest]))


def _cm_small(v: float) -> str:
    return fmt(v, 2 if v < 0.095 else 1)


def uncertainty_words(points: Sequence[ShotPoint], s: Summary) -> str:
    """The shots' own measurement uncertainty beside the spread, in plain words ('' without it)."""
    from puckapp.analysis.spread import median_sigma_cm

    sig = median_sigma_cm(points)
    if sig is None:
        return ""
    text = (f" Each shot's position is known to about \u00b1{_cm_small(sig[0])} cm left\u2013right and "
            f"\u00b1{_cm_small(sig[1])} cm up\u2013down (median 1\u03c3 from the cameras' noise)")
    if not (math.isfinite(s.sd_x_cm) and math.isfinite(s.sd_z_cm)):
        return text + "."
    if max(sig[0] / max(s.sd_x_cm, 1e-9), sig[1] / max(s.sd_z_cm, 1e-9)) < 0.2:
        return text + ", so the spread is the shooting, not the measurement."
    return text + ": a noticeable part of this spread comes from the measurement."


def headline_lines(points: Sequence[ShotPoint], history: Sequence[ShotPoint], *,
                   target_text: str = "target") -> list[tuple[str, str]]:
    """(label, sentence) pairs of the headline block, plain text."""
    s = summarise(points)
    out: list[tuple[str, str]] = []
    out.append(("On target", f"{fmt(s.on_target_pct, 0)} % \u2013 {s.n_on} of "
                             f"{plural(s.n, 'shot')} hit the {target_text}."))
    n_miss = s.n - s.n_on
    if n_miss:
        where = direction(s.miss_x_cm, s.miss_z_cm)
        head = ("no side stands out" if where == "centred"
                else (f"mostly {where}" if n_miss >= 3 else where))
        net = (f"; {s.n_missed_net} missed the net" if s.n_missed_net else "")
        out.append(("Typical miss", f"{head}, {fmt(s.miss_radial_cm, 0)} cm from the centre on "
                                    f"average ({plural(n_miss, 'miss', 'misses')}{net})."))
    else:
        out.append(("Typical miss", "none \u2013 every shot was on target."))
    out.append(("Average shot", f"lands {offset_words(s.mean_x_cm, s.mean_z_cm)}."))
    cells = accuracy_table(points)
    groups = [(f"{c.shot_type} {c.target}", c.grouping_cm) for c in cells if c.n >= 2]
    if groups and len(groups) <= 4:
        text = ", ".join(f"{name} {fmt(g, 0)} cm" for name, g in groups)
        out.append(("Grouping", f"smallest circle holding the shots: {text}."))
    elif s.n >= 2:
        out.append(("Grouping", f"all {s.n} shots fit in a circle of {fmt(s.grouping_cm, 0)} cm."))
    if s.n >= 2:
        out.append(("Spread", f"SD {fmt(s.sd_x_cm, 1)} cm left\u2013right and {fmt(s.sd_z_cm, 1)} cm "
                              f"up\u2013down; RMS distance from the centre {fmt(s.rms_radial_cm, 1)} cm."
                              + uncertainty_words(points, s)))
    else:
        out.append(("Spread", "needs at least two shots." + uncertainty_words(points, s)))
    ch = previous_change(points, history)
    if ch is None:
        out.append(("Since last time", "no earlier session to compare with yet."))
    else:
        p, c = ch.previous, ch.current
        d_on = c.on_target_pct - p.on_target_pct
        d_r = c.mean_radial_cm - p.mean_radial_cm
        closer = (f"{fmt(abs(d_r), 1)} cm {'closer' if d_r < 0 else 'farther'}"
                  if fmt(abs(d_r), 1) != "0.0" else "no change")
        this = (f"this session ({plural(c.n, 'shot')})" if len({q.session_date for q in points}) == 1
                else f"the latest session ({nice_date(ch.current_date)}, {plural(c.n, 'shot')})")
        rough = (" Few shots: read the change as a rough guide."
                 if min(p.n, c.n) < SMALL_N else "")
        out.append(("Since last time",
                    f"{this} against {nice_date(ch.previous_date)} "
                    f"({plural(p.n, 'shot')}): on target {fmt(p.on_target_pct, 0)} % \u2192 "
                    f"{fmt(c.on_target_pct, 0)} % ({fmt(d_on, 0, sign=True)} points); average "
                    f"distance from the centre {fmt(p.mean_radial_cm, 1)} \u2192 "
                    f"{fmt(c.mean_radial_cm, 1)} cm ({closer}).{rough}"))
    return out
