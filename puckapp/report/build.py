"""Build a player's report from the store: stored shots -> ShotPoints -> ReportData -> PDF."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from puckapp.analysis.accuracy import AccuracyCell, ShotPoint, accuracy_table
from puckapp.errors import PuckappError
from puckapp.report.model import ReportData, TargetSpec
from puckapp.report.pdf import write_report

DEFAULT_REPORT_DIR = Path("reports")


@dataclass(frozen=True)
class ReportResult:
    """Where the PDF went (None when only metrics were asked for) and the Appendix B cells."""

    path: Path | None
    cells: list[AccuracyCell]
    n_shots: int


def _point(shot, player, session) -> ShotPoint | None:
    """A stored ok shot as a ShotPoint (impact and measured position relative to the target centre)."""
    pred = shot.prediction or {}
    if shot.status != "ok" or "x_cm" not in pred:
        return None
    tgt = session.target(shot.target)
    m = shot.measured or {}
    # The report's validation takes the impact as E, so a measurement counts only when it was taken
    # on the target plane itself (as every import does; `analyze --evaluate-at` may differ).
    plane = pred.get("plane_y_m")
    same_plane = plane is None or m.get("y_m") is None or abs(m["y_m"] - plane) < 1e-3
    has_m = "x_cm" in m and "error_x_cm" in m and same_plane
    return ShotPoint(
        shot_type=shot.shot_type, target=shot.target, x_m=pred["x_cm"] / 100.0, z_m=pred["z_cm"] / 100.0,
        speed_mps=float((shot.launch or {}).get("speed_mps", float("nan"))),
        target_diameter_m=tgt.diameter_m, target_height_m=tgt.height_m, player=player.name,
        handedness=player.hand, session_date=session.date,
        measured_x_m=m["x_cm"] / 100.0 if has_m else None,
        measured_z_m=m["z_cm"] / 100.0 if has_m else None,
        evaluation_y_m=m.get("y_m") if has_m else None)


def shot_points(store, *, player=None, session_ids=None, date_from: str | None = None,
                date_to: str | None = None) -> list[ShotPoint]:
    """ShotPoints of stored ok shots, filtered by player, sessions and/or a date range."""
    from puckapp.store import get_player, list_players, list_sessions, list_shots

    players = {p.id: p for p in list_players(store)}
    sessions = {s.id: s for s in list_sessions(store)}
    if session_ids is not None:
        sessions = {i: sessions[i] for i in session_ids if i in sessions}
    if date_from:
        sessions = {i: s for i, s in sessions.items() if s.date >= date_from}
    if date_to:
        sessions = {i: s for i, s in sessions.items() if s.date <= date_to}
    who = get_player(store, player) if player is not None else None
    out = []
    for shot in list_shots(store, player=who.id if who else None):
        if shot.session_id in sessions:
            p = _point(shot, players[shot.player_id], sessions[shot.session_id])
            if p is not None:
                out.append(p)
    return out


def accuracy_cells(store, player, session_id: int | None = None) -> list[AccuracyCell]:
    """The Appendix B cells of one player (one session, or all of them)."""
    return accuracy_table(shot_points(store, player=player,
                                      session_ids=None if session_id is None else [session_id]))


def default_report_path(player: str, label: str, directory: Path = DEFAULT_REPORT_DIR) -> Path:
    slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{player}_{label}").strip("_")
    return directory / f"{slug}.pdf"


def write_player_report(store, player, session_id: int | None = None, out: str | Path | None = None, *,
                        date_from: str | None = None, date_to: str | None = None,
                        write_pdf: bool = True, page_size: str = "A4") -> ReportResult:
    """The Appendix B report of a player for a session (or a date range / all sessions)."""
    from puckapp.store import get_player, get_session, list_sessions

    who = get_player(store, player)
    if session_id is not None:
        sessions = [get_session(store, session_id)]
    else:
        sessions = [s for s in list_sessions(store)
                    if (not date_from or s.date >= date_from) and (not date_to or s.date <= date_to)]
    ids = [s.id for s in sessions]
    points = shot_points(store, player=who.id, session_ids=ids)
    cells = accuracy_table(points)
    if not write_pdf:
        return ReportResult(None, cells, len(points))
    if not points:
        where = f"session {session_id}" if session_id is not None else "the selected sessions"
        raise PuckappError(f"player '{who.name}' has no analysed shots in {where}: nothing to report")
    study = shot_points(store, session_ids=ids)
    used = sorted({p.session_date for p in points})
    sessions_used = [s for s in sessions if s.date in used]
    targets: dict[str, TargetSpec] = {}
    for s in sessions_used:
        for t in s.targets:
            targets.setdefault(t.name, TargetSpec(t.name, t.diameter_m, t.height_m))
    facility = ", ".join(sorted({s.facility for s in sessions_used if s.facility}))
    air = "; ".join(
        f"{s.date}: {s.temperature_c:.1f} degC, {s.humidity_pct:.0f} % RH, {s.pressure_pa / 100:.0f} hPa"
        + (f", {s.air_density:.3f} kg/m3" if s.air_density else "")
        for s in sessions_used if s.temperature_c is not None)
    data = ReportData(player=who.name, points=tuple(points), handedness=who.hand, sessions=tuple(used),
                      facility=facility, air_conditions=air,
                      targets=tuple(t for name, t in targets.items() if any(p.target == name for p in points)),
                      study_points=tuple(study) if len({p.player for p in study}) > 1 else None,
                      page_size=page_size)
    label = sessions[0].date if session_id is not None else (f"{used[0]}_to_{used[-1]}" if len(used) > 1 else used[0])
    path = Path(out) if out else default_report_path(who.name, label)
    if not path.parent.exists():
        try:
            path.parent.mkdir(parents=True)
        except OSError as exc:
            raise PuckappError(f"{path}: cannot create folder {path.parent}: {exc.strerror or exc}") from None
    tmp = path.with_name(path.name + ".part")
    try:
        write_report(data, tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return ReportResult(path, cells, len(points))
