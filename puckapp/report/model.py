"""Input values of the PDF accuracy report: plain data, no database rows."""

from __future__ import annotations

from dataclasses import dataclass

from puckapp.analysis.accuracy import NET_HEIGHT_M, NET_WIDTH_M, ShotPoint, targets_of

__all__ = ["NET_HEIGHT_M", "NET_WIDTH_M", "ExcludedShot", "ReportData", "TargetSpec"]


@dataclass(frozen=True)
class TargetSpec:
    """A target disc on the target plane, and where the virtual net sits relative to it.

    net_offset_x_m: horizontal position of the net-opening centre relative to the target centre
    (+ right); 0 means the target is centred left-right in the net (Fig. 6). The net stands on the
    ice, so its opening spans z = -height_m .. NET_HEIGHT_M - height_m relative to the target.
    """

    name: str
    diameter_m: float = 0.327
    height_m: float = 0.76
    net_offset_x_m: float = 0.0


@dataclass(frozen=True)
class ExcludedShot:
    """A shot of the report's scope that is not in its numbers, and why (thesis 4.4.4 exclusions)."""

    file: str
    shot_type: str
    target: str
    date: str
    status: str                    # "excluded" | "error"
    reasons: tuple[str, ...] = ()
    shot_id: int | None = None     # the stored shot (tells apart captures with the same file name)


@dataclass(frozen=True)
class ReportData:
    """Everything one player's Shot Accuracy Report shows.

    sessions: ISO dates of the report's sessions; empty -> the points' session_date values.
    targets: empty -> one TargetSpec per target name in points (diameter/height of its first shot).
    history: the player's analysed shots of every session up to the report's last one; the trend
    and "since the previous session" use it (None -> the points themselves).
    study_points: all players' shots, for the staff report's study averages (pooled).
    model: one line naming the flight model and options behind the numbers.
    staff: add the staff pages (exclusions, study averages, validation, Bland-Altman, Fig. 6).
    """

    player: str
    points: tuple[ShotPoint, ...]
    handedness: str = ""              # "L" | "R" | ""
    player_id: int | None = None
    sessions: tuple[str, ...] = ()
    facility: str = ""
    air_conditions: tuple[str, ...] = ()   # one line per session
    targets: tuple[TargetSpec, ...] = ()
    study_points: tuple[ShotPoint, ...] | None = None
    history: tuple[ShotPoint, ...] | None = None
    excluded: tuple[ExcludedShot, ...] = ()
    model: str = ""
    scope: str = ""                   # what the report covers, e.g. "Session 3 (12 Dec 2026)"
    staff: bool = False
    page_size: str = "A4"             # "A4" | "letter"
    title: str = "Shooting Accuracy Report"
    keywords: str = ""                # the report's identity (see report.naming)
    pool_text: str = ""               # how study_points was defined, one line ("all players of ...")

    def __post_init__(self) -> None:
        # Accept lists (and one conditions string) from callers but store tuples: the value stays
        # immutable.
        if isinstance(self.air_conditions, str):
            object.__setattr__(self, "air_conditions",
                               (self.air_conditions,) if self.air_conditions else ())
        for name in ("points", "sessions", "targets", "study_points", "history", "excluded",
                     "air_conditions"):
            v = getattr(self, name)
            if v is not None and not isinstance(v, tuple):
                object.__setattr__(self, name, tuple(v))

    def resolved_targets(self) -> tuple[TargetSpec, ...]:
        """The given targets, plus any target named in the points but not given."""
        given = {t.name: t for t in self.targets}
        out = list(self.targets)
        for name in targets_of(self.points):
            if name not in given:
                first = next(p for p in self.points if p.target == name)
                out.append(TargetSpec(name, first.target_diameter_m, first.target_height_m,
                                      first.net_offset_x_m))
        return tuple(out)

    def resolved_sessions(self) -> tuple[str, ...]:
        """Session dates, oldest first: the given ones, else those of the points."""
        if self.sessions:
            return tuple(sorted(self.sessions))
        return tuple(sorted({p.session_date for p in self.points if p.session_date}))

    def resolved_history(self) -> tuple[ShotPoint, ...]:
        return self.points if self.history is None else self.history
