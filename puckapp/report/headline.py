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
ALPHA = 0.05         # a change with p at or above this is "within chance"
KEEP_IT_UP_PCT = 80.0     # work_on: on target this often -> raise the difficulty
TYPE_GAP_POINTS = 20.0    # work_on: one shot type this many points worse on target -> that type
TYPE_MIN_N = 5            # work_on: shots each type needs for the comparison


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


def summarise(points: Sequence[ShotPoint], *, grouping: bool = True) -> Summary:
    """The headline figures of points (all targets together, each relative to its own centre);
    grouping=False skips the smallest enclosing circle (nan) where nothing reads it."""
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
        grouping_cm=100.0 * grouping_size_m(points) if grouping else math.nan,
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
    test: ChangeTest | None = None


@dataclass(frozen=True)
class ChangeTest:
    """Is the change more than chance? Fisher's exact test of the on-target counts and Welch's t-test
    of the distances from the centre (two-sided)."""

    p_on_target: float
    p_distance: float

    @property
    def within_chance(self) -> bool:
        return not (self.p_on_target < ALPHA or self.p_distance < ALPHA)

    def to_json(self) -> dict:
        def num(v: float) -> float | None:
            return v if math.isfinite(v) else None
        return {"p_on_target": num(self.p_on_target), "p_distance": num(self.p_distance),
                "within_chance": self.within_chance}


def change_test(before: Sequence[ShotPoint], after: Sequence[ShotPoint]) -> ChangeTest:
    """Fisher's exact test (on target against not, before against after) and Welch's t-test of the
    radial distances; nan where a side has too few shots."""
    from scipy import stats

    k0, k1 = sum(p.on_target for p in before), sum(p.on_target for p in after)
    p_on = (float(stats.fisher_exact([[k0, len(before) - k0], [k1, len(after) - k1]])[1])
            if before and after else math.nan)
    r0 = [p.radial_m for p in before]
    r1 = [p.radial_m for p in after]
    if len(r0) >= 2 and len(r1) >= 2 and (np.ptp(r0) > 0 or np.ptp(r1) > 0):
        p_r = float(stats.ttest_ind(r0, r1, equal_var=False).pvalue)
    else:
        p_r = math.nan
    return ChangeTest(p_on, p_r)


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
    before = [p for p in history if p.session_date == prev]
    after = [p for p in scope_points if p.session_date == latest]
    return Change(prev, summarise(before, grouping=False), latest, summarise(after, grouping=False),
                  change_test(before, after))


def _cm_small(v: float) -> str:
    return fmt(v, 2 if v < 0.095 else 1)


def accuracy_words(points: Sequence[ShotPoint], accuracy: dict) -> str:
    """How well the positions are known, in plain words: the validated model error of the report's
    sessions (with what it is), else the thesis's MAE for that distance; then the per-shot sigma as
    what it is ('' without any accuracy)."""
    from puckapp.analysis.spread import median_sigma_cm

    if not accuracy:
        return ""
    vals = list(accuracy.values())
    lo, hi = min(a.error_cm for a in vals), max(a.error_cm for a in vals)
    size = f"\u00b1{fmt(lo, 1)} cm" if fmt(lo, 1) == fmt(hi, 1) else f"\u00b1{fmt(lo, 1)}\u2013{fmt(hi, 1)} cm"
    validated = [a for a in vals if a.source == "validated"]
    parts = []
    if validated:
        n = sum(a.n_validation for a in validated)
        parts.append(f"the model's mean error against the cameras on {plural(n, 'measured shot')} of "
                     "these sessions")
    thesis = [a for a in vals if a.source == "thesis"]
    if thesis:
        kinds = ", ".join(dict.fromkeys(f"{a.shot_type} {a.distance}" for a in thesis))
        parts.append(f"{'for ' + kinds + ', not measured here, ' if validated else ''}the thesis's "
                     f"mean model error (Table 3{'' if validated else ', for ' + kinds})")
    text = f"each shot's position is known to about {size} (" + "; ".join(parts) + ")."
    sig = median_sigma_cm(points)
    if sig is not None:
        text += (f" The per-shot \u03c3 of \u00b1{_cm_small(max(sig))} cm (median) counts only the "
                 "cameras' marker noise.")
    return text


def edge_count(points: Sequence[ShotPoint], accuracy: dict) -> int:
    """Shots whose on-target call would change within their group's position error."""
    from puckapp.analysis.validation import on_the_edge

    return sum(1 for p in points if (p.shot_type, p.target) in accuracy
               and on_the_edge(p, accuracy[(p.shot_type, p.target)].error_cm))


def work_on(points: Sequence[ShotPoint]) -> str:
    """One line on what to work on, by the rules of docs/report.md ("What to work on")."""
    from puckapp.analysis.accuracy import SHOT_TYPE_ORDER, order_names

    s = summarise(points, grouping=False)
    if s.n < 3:
        return "Take more shots: advice needs at least 3."
    if s.on_target_pct >= KEEP_IT_UP_PCT:
        return (f"Keep it up: {fmt(s.on_target_pct, 0)} % on target. Make it harder: the far target "
                "or a smaller one.")
    types = order_names([p.shot_type for p in points], SHOT_TYPE_ORDER)
    by_type = {t: summarise([p for p in points if p.shot_type == t], grouping=False) for t in types}
    ok = [t for t in types if by_type[t].n >= TYPE_MIN_N]
    if len(ok) >= 2:
        worst = min(ok, key=lambda t: by_type[t].on_target_pct)
        best = max(ok, key=lambda t: by_type[t].on_target_pct)
        gap = by_type[best].on_target_pct - by_type[worst].on_target_pct
        if gap >= TYPE_GAP_POINTS:
            return (f"Work on the {worst} shot: {fmt(by_type[worst].on_target_pct, 0)} % on target "
                    f"against {fmt(by_type[best].on_target_pct, 0)} % for the {best} shot.")
    bias = math.hypot(s.mean_x_cm, s.mean_z_cm)
    scatter = math.sqrt((s.sd_x_cm ** 2 + s.sd_z_cm ** 2) / 2.0)
    if bias >= CENTRED_CM and bias >= scatter:
        aim = direction(-s.mean_x_cm, -s.mean_z_cm).replace("high", "higher").replace("low", "lower")
        aim = aim.replace("to the ", "more to the ") if aim.startswith("to the") else aim
        return (f"Aim: your shots land {offset_words(s.mean_x_cm, s.mean_z_cm)} on average; "
                f"aim {aim} to centre them.")
    return (f"Work on consistency: your shots scatter {fmt(scatter, 0)} cm around their average, "
            f"more than the {fmt(bias, 0)} cm the average misses the centre by.")


def headline_lines(points: Sequence[ShotPoint], history: Sequence[ShotPoint], *,
                   target_text: str = "target", accuracy: dict | None = None) -> list[tuple[str, str]]:
    """(label, sentence) pairs of the headline block, plain text. accuracy: PositionAccuracy per
    (shot type, target) (analysis.validation.position_accuracy) for the accuracy and edge words."""
    s = summarise(points)
    accuracy = accuracy or {}
    out: list[tuple[str, str]] = [("Work on", work_on(points))]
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
                              f"up\u2013down; RMS distance from the centre {fmt(s.rms_radial_cm, 1)} cm."))
    else:
        out.append(("Spread", "needs at least two shots."))
    acc = accuracy_words(points, accuracy)
    if acc:
        edge = edge_count(points, accuracy)
        acc = acc[0].upper() + acc[1:]
        if edge:
            acc += (f" {plural(edge, 'shot')} {'lands' if edge == 1 else 'land'} within that of the "
                    "target's edge: \u201con the edge\u201d, the call could go either way.")
        out.append(("Accuracy", acc))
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
        t = ch.test
        if t is not None and t.within_chance:
            rough = (f" The change is within chance (Fisher's exact test p = {fmt(t.p_on_target, 2)} for "
                     f"on target, Welch's t-test p = {fmt(t.p_distance, 2)} for the distance): "
                     "it may be luck, not progress." + rough)
        elif t is not None:
            rough = (f" More than chance would explain (on target p = {fmt(t.p_on_target, 2)}, "
                     f"distance p = {fmt(t.p_distance, 2)}, Fisher's exact and Welch's t-test)."
                     + rough)
        out.append(("Since last time",
                    f"{this} against {nice_date(ch.previous_date)} "
                    f"({plural(p.n, 'shot')}): on target {fmt(p.on_target_pct, 0)} % \u2192 "
                    f"{fmt(c.on_target_pct, 0)} % ({fmt(d_on, 0, sign=True)} points); average "
                    f"distance from the centre {fmt(p.mean_radial_cm, 1)} \u2192 "
                    f"{fmt(c.mean_radial_cm, 1)} cm ({closer}).{rough}"))
    return out
