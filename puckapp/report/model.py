"""Input values of the PDF accuracy report: plain data, no database rows."""

from __future__ import annotations

from dataclasses import dataclass

from puckapp.analysis.accuracy import SessionAccuracy, ShotPoint, targets_of

NET_WIDTH_M = 1.83   # regulation goal opening, inside posts
NET_HEIGHT_M = 1.22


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
class ReportData:
    """Everything one player's Shot Accuracy Report shows.

    sessions: session labels or ISO dates; empty -> taken from the points' session_date values.
    targets: empty -> one TargetSpec per target name in points (diameter/height of its first shot).
    study_points: all players' shots, for "Average Values for All Study Participants" (pooled).
    session_accuracy: per-session cells for the trend page; None -> computed from the points'
    session_date (the trend page appears with two or more sessions).
    """

    player: str
    points: tuple[ShotPoint, ...]
    handedness: str = ""              # "L" | "R" | ""
    sessions: tuple[str, ...] = ()
    facility: str = ""
    air_conditions: str = ""
    targets: tuple[TargetSpec, ...] = ()
    study_points: tuple[ShotPoint, ...] | None = None
    session_accuracy: tuple[SessionAccuracy, ...] | None = None
    page_size: str = "A4"             # "A4" | "letter"
    title: str = "Shooting Accuracy Report"

    def __post_init__(self) -> None:
        # Accept lists from callers but store tuples, so the value stays immutable.
        for name in ("points", "sessions", "targets", "study_points", "session_accuracy"):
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
                out.append(TargetSpec(name, first.target_diameter_m, first.target_height_m))
        return tuple(out)

    def resolved_sessions(self) -> tuple[str, ...]:
        """Session labels: the given ones, else the sorted distinct session dates of the points."""
        if self.sessions:
            return self.sessions
        return tuple(sorted({p.session_date for p in self.points if p.session_date}))
