"""Shot-accuracy metrics of the thesis' sample report (Appendix B), per shot type x target.

Inputs are plain `ShotPoint` values (impact relative to the target centre, metres); outputs are
`AccuracyCell` values in the units people read (cm, m/s, %).

Conventions:
- x > 0 is right of the target centre, z > 0 is above it (negative = left / below).
- A shot is *on target* when its radial distance sqrt(x^2 + z^2) <= target radius (boundary counts
  as on target). On-target shots count only as "on_target" in the quadrant breakdown.
- Off-target shots exactly on an axis: x == 0 counts as right, z == 0 counts as top (i.e. the
  tests are x >= 0 -> right, z >= 0 -> top), so every shot falls in exactly one category.
- "Missed the net" is its own category: an off-target shot whose impact lies outside the regulation
  net opening (1.83 m x 1.22 m standing on the ice, centred left-right on the target unless
  ShotPoint.net_offset_x_m says otherwise; the posts, crossbar and ice line count as inside).
  The four quadrants hold only the misses inside the net.
- Spread: SD (ddof = 1) of the left-right and vertical positions and the RMS radial distance
  sqrt(mean(x^2 + z^2)), which is the mean miss and the spread together in one number.
- Study averages ("Average Values for All Study Participants"): by default the same metrics over the
  pooled shots of all players (`method="pooled"`). Appendix B's study grouping sizes (134-159 cm)
  exceed nearly every single-player grouping, which a mean of per-player groupings could not do,
  so the pooled reading matches the thesis; `method="player_mean"` (mean of per-player cell
  values) is available too.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy import stats

from puckapp.analysis.geometry import minimum_enclosing_circle

QUADRANT_KEYS: tuple[str, ...] = ("on_target", "top_left", "top_right", "bottom_left", "bottom_right",
                                  "missed_net")
NET_WIDTH_M = 1.83   # regulation goal opening, inside the posts
NET_HEIGHT_M = 1.22
SHOT_TYPE_ORDER: tuple[str, ...] = ("wrist", "slap")
TARGET_ORDER: tuple[str, ...] = ("near", "far")
JSON_KEYS: tuple[str, ...] = (
    "shot_type", "target", "n", "mean_lr_cm", "mean_vertical_cm", "mean_radial_cm",
    "grouping_cm", "mean_speed_mps", "on_target_pct", "quadrants",
    "sd_lr_cm", "sd_vertical_cm", "rms_radial_cm",
)


@dataclass(frozen=True)
class ShotPoint:
    """One shot's impact on the target plane relative to the target centre (SI units)."""

    shot_type: str           # "wrist" | "slap"
    target: str              # target name, e.g. "near", "far"
    x_m: float               # impact relative to target centre, + right
    z_m: float               # + up
    speed_mps: float         # launch speed
    target_diameter_m: float = 0.327
    target_height_m: float = 0.76      # height of target centre above the ice
    player: str = ""
    handedness: str = ""     # "L" | "R" | ""
    session_date: str = ""   # ISO date
    measured_x_m: float | None = None  # measured position M relative to target centre, if any
    measured_z_m: float | None = None
    evaluation_y_m: float | None = None   # distance of the evaluation plane, if measured
    net_offset_x_m: float = 0.0   # net-opening centre relative to the target centre, + right
    # The impact's 1 sigma uncertainty from the capture's own marker noise (capture/uncertainty.py).
    sigma_x_m: float | None = None
    sigma_z_m: float | None = None
    sigma_corr: float | None = None
    # Launch figures of thesis Table 2 beside the speed (nan when not stored), and the target plane.
    spin_rps: float = math.nan
    aoa_deg: float = math.nan
    plane_y_m: float | None = None      # distance of the target plane along +Y, m
    session_id: int | None = None
    model: str = ""                     # the flight model behind the impact, one line (report.build)

    @property
    def radial_m(self) -> float:
        return math.hypot(self.x_m, self.z_m)

    @property
    def on_target(self) -> bool:
        return self.radial_m <= self.target_diameter_m / 2.0

    @property
    def in_net(self) -> bool:
        """Inside the net opening (edges count as inside): on the target plane between the posts,
        from the ice up to the crossbar."""
        half = NET_WIDTH_M / 2.0 + 1e-9
        return (abs(self.x_m - self.net_offset_x_m) <= half
                and -self.target_height_m - 1e-9 <= self.z_m <= NET_HEIGHT_M - self.target_height_m + 1e-9)

    @property
    def has_measurement(self) -> bool:
        return self.measured_x_m is not None and self.measured_z_m is not None

    @property
    def has_sigma(self) -> bool:
        return (self.sigma_x_m is not None and self.sigma_z_m is not None
                and math.isfinite(self.sigma_x_m) and math.isfinite(self.sigma_z_m)
                and self.sigma_x_m > 0 and self.sigma_z_m > 0)


@dataclass(frozen=True)
class AccuracyCell:
    """Appendix B metrics for one shot type x target (cm, m/s, %); NaN where n == 0."""

    shot_type: str
    target: str
    n: int
    mean_lr_cm: float
    mean_vertical_cm: float
    mean_radial_cm: float
    grouping_cm: float
    mean_speed_mps: float
    on_target_pct: float
    quadrants: dict[str, float] = field(default_factory=dict)
    sd_lr_cm: float = math.nan          # SD of the left-right positions (ddof 1; NaN for n < 2)
    sd_vertical_cm: float = math.nan    # SD of the vertical positions
    rms_radial_cm: float = math.nan     # sqrt(mean(x^2 + z^2))

    def to_json(self) -> dict:
        """The contract keys only; NaN becomes None so the dict serialises as strict JSON."""

        def clean(v: float) -> float | None:
            return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)

        return {
            "shot_type": self.shot_type,
            "target": self.target,
            "n": int(self.n),
            "mean_lr_cm": clean(self.mean_lr_cm),
            "mean_vertical_cm": clean(self.mean_vertical_cm),
            "mean_radial_cm": clean(self.mean_radial_cm),
            "grouping_cm": clean(self.grouping_cm),
            "mean_speed_mps": clean(self.mean_speed_mps),
            "on_target_pct": clean(self.on_target_pct),
            "quadrants": {k: clean(self.quadrants.get(k, math.nan)) for k in QUADRANT_KEYS},
            "sd_lr_cm": clean(self.sd_lr_cm),
            "sd_vertical_cm": clean(self.sd_vertical_cm),
            "rms_radial_cm": clean(self.rms_radial_cm),
        }


def quadrant_of(p: ShotPoint) -> str:
    """Category of one shot: "on_target", "missed_net", or the quadrant of a miss inside the net
    (axis ties -> right / top)."""
    if p.on_target:
        return "on_target"
    if not p.in_net:
        return "missed_net"
    vert = "top" if p.z_m >= 0.0 else "bottom"
    horiz = "right" if p.x_m >= 0.0 else "left"
    return f"{vert}_{horiz}"


def quadrant_counts(points: Sequence[ShotPoint]) -> dict[str, int]:
    """Number of shots per category (keys QUADRANT_KEYS)."""
    counts = dict.fromkeys(QUADRANT_KEYS, 0)
    for p in points:
        counts[quadrant_of(p)] += 1
    return counts


def quadrant_breakdown(points: Sequence[ShotPoint]) -> dict[str, float]:
    """Percentage of shots per category (keys QUADRANT_KEYS, summing to 100); NaN if no shots."""
    n = len(points)
    return {k: (100.0 * c / n if n else math.nan) for k, c in quadrant_counts(points).items()}


def grouping_size_m(points: Sequence[ShotPoint]) -> float:
    """Diameter of the smallest circle containing all impacts (m); 0 for one shot, NaN for none."""
    if not points:
        return math.nan
    xz = np.array([(p.x_m, p.z_m) for p in points], dtype=float)
    return minimum_enclosing_circle(xz).diameter


def accuracy_cell(points: Sequence[ShotPoint], shot_type: str, target: str) -> AccuracyCell:
    """Metrics of the given points (assumed to be one shot type x target) as an AccuracyCell."""
    n = len(points)
    if n == 0:
        return AccuracyCell(shot_type, target, 0, *([math.nan] * 6),
                            quadrants=dict.fromkeys(QUADRANT_KEYS, math.nan))
    x = np.array([p.x_m for p in points], dtype=float)
    z = np.array([p.z_m for p in points], dtype=float)
    v = np.array([p.speed_mps for p in points], dtype=float)
    on = np.array([p.on_target for p in points], dtype=bool)
    sd = (lambda a: 100.0 * float(np.std(a, ddof=1))) if n >= 2 else (lambda a: math.nan)
    return AccuracyCell(
        shot_type=shot_type,
        target=target,
        n=n,
        mean_lr_cm=100.0 * float(np.mean(x)),
        mean_vertical_cm=100.0 * float(np.mean(z)),
        mean_radial_cm=100.0 * float(np.mean(np.hypot(x, z))),
        grouping_cm=100.0 * grouping_size_m(points),
        mean_speed_mps=float(np.mean(v)),
        on_target_pct=100.0 * float(np.mean(on)),
        quadrants=quadrant_breakdown(points),
        sd_lr_cm=sd(x),
        sd_vertical_cm=sd(z),
        rms_radial_cm=100.0 * float(np.sqrt(np.mean(x * x + z * z))),
    )


def order_names(seen: Iterable[str], preferred: tuple[str, ...]) -> list[str]:
    """Preferred names first (in that order), then the rest in first-seen order."""
    seen_list = list(dict.fromkeys(seen))
    return [s for s in preferred if s in seen_list] + [s for s in seen_list if s not in preferred]


def shot_types_of(points: Iterable[ShotPoint]) -> list[str]:
    return order_names((p.shot_type for p in points), SHOT_TYPE_ORDER)


def targets_of(points: Iterable[ShotPoint]) -> list[str]:
    return order_names((p.target for p in points), TARGET_ORDER)


def group_points(points: Iterable[ShotPoint]) -> dict[tuple[str, str], list[ShotPoint]]:
    """Points by (shot_type, target), keys in the stable table order; only non-empty groups."""
    pts = list(points)
    groups: dict[tuple[str, str], list[ShotPoint]] = {}
    for st in shot_types_of(pts):
        for tg in targets_of(pts):
            sel = [p for p in pts if p.shot_type == st and p.target == tg]
            if sel:
                groups[(st, tg)] = sel
    return groups


def accuracy_table(points: Iterable[ShotPoint]) -> list[AccuracyCell]:
    """One AccuracyCell per non-empty shot type x target: wrist before slap, "near" before "far"
    (other names after, in first-seen order)."""
    return [accuracy_cell(sel, st, tg) for (st, tg), sel in group_points(points).items()]


def study_average_table(
    points: Iterable[ShotPoint], method: Literal["pooled", "player_mean"] = "pooled"
) -> list[AccuracyCell]:
    """Appendix B's "Average Values for All Study Participants".

    pooled: the metrics over all players' shots together (default, see module docstring).
    player_mean: per-player cells, then the unweighted mean of each metric over the players who
    have shots in that cell; n is the total number of shots.
    """
    pts = list(points)
    if method == "pooled":
        return accuracy_table(pts)
    if method != "player_mean":
        raise ValueError(f"unknown study average method {method!r}")
    players = list(dict.fromkeys(p.player for p in pts))
    per_player = [
        {(c.shot_type, c.target): c for c in accuracy_table([p for p in pts if p.player == pl])}
        for pl in players
    ]
    out: list[AccuracyCell] = []
    for key in group_points(pts):
        cells = [d[key] for d in per_player if key in d]

        def avg(attr: str) -> float:
            return float(np.mean([getattr(c, attr) for c in cells]))

        out.append(AccuracyCell(
            shot_type=key[0], target=key[1], n=sum(c.n for c in cells),
            mean_lr_cm=avg("mean_lr_cm"), mean_vertical_cm=avg("mean_vertical_cm"),
            mean_radial_cm=avg("mean_radial_cm"), grouping_cm=avg("grouping_cm"),
            mean_speed_mps=avg("mean_speed_mps"), on_target_pct=avg("on_target_pct"),
            quadrants={k: float(np.mean([c.quadrants[k] for c in cells])) for k in QUADRANT_KEYS},
            sd_lr_cm=avg("sd_lr_cm"), sd_vertical_cm=avg("sd_vertical_cm"),
            rms_radial_cm=avg("rms_radial_cm"),
        ))
    return out


@dataclass(frozen=True)
class SessionAccuracy:
    """Accuracy cells of one session, for trend charts (label shown on the axis, ISO date to sort)."""

    label: str
    date: str
    cells: tuple[AccuracyCell, ...]
    overall: AccuracyCell    # all of the session's shots together (shot_type = target = "all")


def session_accuracy(points: Iterable[ShotPoint]) -> list[SessionAccuracy]:
    """Per session_date accuracy, sorted by date (points without a date form one "" session)."""
    pts = list(points)
    dates = sorted(dict.fromkeys(p.session_date for p in pts))
    out = []
    for d in dates:
        sel = [p for p in pts if p.session_date == d]
        out.append(SessionAccuracy(label=d or "undated", date=d, cells=tuple(accuracy_table(sel)),
                                   overall=accuracy_cell(sel, "all", "all")))
    return out


# ----------------------------------------------------------------------------- intervals, trends

CONFIDENCE = 0.95


def proportion_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval of k successes in n trials, as percentages; NaN for n == 0."""
    if n <= 0:
        return math.nan, math.nan
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence, method="wilson")
    return 100.0 * float(ci.low), 100.0 * float(ci.high)


def mean_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Student-t interval of the mean of values; NaN for fewer than two values or no spread."""
    a = np.asarray(values, dtype=float)
    if a.size < 2:
        return math.nan, math.nan
    sem = float(stats.sem(a))
    if sem == 0.0:
        m = float(a.mean())
        return m, m
    lo, hi = stats.t.interval(confidence, a.size - 1, loc=float(a.mean()), scale=sem)
    return float(lo), float(hi)


@dataclass(frozen=True)
class TrendPoint:
    """One session of a player's trend: n, on-target % and mean radial distance with 95 % intervals."""

    date: str
    n: int
    n_on_target: int
    on_target_pct: float
    on_target_lo: float
    on_target_hi: float
    mean_radial_cm: float
    mean_radial_lo: float
    mean_radial_hi: float


def session_trend(points: Iterable[ShotPoint]) -> list[TrendPoint]:
    """Per session_date (oldest first): all of the session's shots together, with intervals."""
    by_date: dict[str, list[ShotPoint]] = {}
    for p in points:
        by_date.setdefault(p.session_date, []).append(p)
    out = []
    for d in sorted(by_date):
        sel = by_date[d]
        k = sum(p.on_target for p in sel)
        radial = [100.0 * p.radial_m for p in sel]
        lo, hi = proportion_interval(k, len(sel))
        rlo, rhi = mean_interval(radial)
        out.append(TrendPoint(d, len(sel), k, 100.0 * k / len(sel), lo, hi,
                              float(np.mean(radial)), rlo, rhi))
    return out
