"""Build a player's report from the store: stored shots -> ShotPoints -> ReportData -> PDF.

File names come from report.naming (Unicode letters, player id, sessions, <= 120 bytes). An existing
file is replaced only when it is the same report (same player, sessions and kind: the result says
`replaced`); another player's or session's report at that path is never overwritten.
"""

from __future__ import annotations

import os
import uuid
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from puckapp.analysis.accuracy import AccuracyCell, ShotPoint, accuracy_table
from puckapp.errors import PuckappError
from puckapp.report.figures import player_figures
from puckapp.report.model import ExcludedShot, ReportData, TargetSpec
from puckapp.report.naming import (
    identity_text, report_filename, report_identity, scope_label,
)
from puckapp.report.pdf import write_report
from puckapp.report.text import clean, fmt, nice_date, plural

DEFAULT_REPORT_DIR = Path("reports")


@dataclass(frozen=True)
class SessionReportResult:
    """The session summary: where the PDF went (None for metrics only), one row per player, counts."""

    path: Path | None
    rows: tuple = ()
    n_shots: int = 0
    n_excluded: int = 0
    replaced: bool = False


@dataclass(frozen=True)
class ReportResult:
    """Where the PDF went (None when only metrics were asked for), the Appendix B cells and what
    was left out."""

    path: Path | None
    cells: list[AccuracyCell]
    n_shots: int
    n_excluded: int = 0
    replaced: bool = False
    staff: bool = False
    message: str = ""                  # set when nothing could be analysed: why
    excluded: tuple[ExcludedShot, ...] = field(default=(), repr=False)
    pool: Pool | None = None           # every player's shots of the report's sessions
    study_points: tuple = field(default=(), repr=False)
    figures: dict = field(default_factory=dict, repr=False)   # report.figures.player_figures


# ----------------------------------------------------------------------------- the report's own scope

@dataclass(frozen=True)
class Pool:
    """The shots the staff pages pool: every player's analysed shots of exactly the report's sessions."""

    sessions: tuple[int, ...]          # session ids, oldest first
    players: tuple[str, ...]           # player names, in name order
    shots: int
    text: str                          # the one line each pooling page prints


def report_sessions(store, who, own_shots, session_id: int | None, date_from: str | None,
                    date_to: str | None) -> list:
    """The sessions a player's report covers, oldest first: the given session; else the sessions of
    the date range (or of all time) that this player shot in. Never another group's session."""
    from puckapp.store import get_session, list_sessions

    if session_id is not None:
        return [get_session(store, session_id)]
    shot_in = {s.session_id for s in own_shots}
    sessions = [s for s in list_sessions(store) if s.id in shot_in
                and (not date_from or s.date >= date_from) and (not date_to or s.date <= date_to)]
    return sorted(sessions, key=lambda s: (s.date, s.id))


def _pool_shots(store, who, staff: bool) -> list:
    """Every stored shot (the player's and the pool's). A damaged row is left out with a warning
    when it is this player's, or any in a staff report; another player's is left out quietly from
    a player report, which only pools it."""
    import warnings

    from puckapp.store import list_shots

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        shots = list_shots(store)
    for w in caught:
        if staff or f", player {who.name})" in str(w.message) or not issubclass(w.category, UserWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return shots


def _figures(store, who, sessions, own, points, study, warned: set | None = None) -> dict:
    """player_figures with the history the PDF would use (the player's sessions up to the last)."""
    from puckapp.store import list_sessions

    last = max(((s.date, s.id) for s in sessions if any(x.session_id == s.id for x in own)), default=None)
    history = shot_points(store, player=who.id, shots=own, warned=warned,
                          session_ids=[s.id for s in list_sessions(store) if last and (s.date, s.id) <= last])
    return player_figures(points, history, study)


def _id_list(ids) -> str:
    ids = [str(i) for i in ids]
    if not ids:
        return "none"
    return ids[0] if len(ids) == 1 else ", ".join(ids[:-1]) + " and " + ids[-1]


def pool_of(sessions, study_points) -> Pool:
    """The pool of these sessions' analysed shots, and its one-line definition."""
    from puckapp.store.players import name_sort_key

    ids = tuple(s.id for s in sessions)
    players = tuple(sorted({p.player for p in study_points}, key=name_sort_key))
    text = (f"all players of {'session' if len(ids) == 1 else 'sessions'} {_id_list(ids)}: "
            f"{plural(len(players), 'player')}, {plural(len(study_points), 'shot')}")
    return Pool(ids, players, len(study_points), text)


MAX_POSITION_CM = 10_000.0  # a stored impact or measurement farther than 100 m from the target: damaged
MAX_SIGMA_CM = 10_000.0


def _number(v) -> float | None:
    """v as a float when it is a real, finite number (not a bool, None, text or NaN)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        x = float(v)
    except OverflowError:  # a 400-digit integer
        return None
    return x if x == x and abs(x) != float("inf") else None


def unusable(shot, session) -> str | None:
    """Why a stored ok shot's values cannot be reported (a damaged or extreme stored value), or None."""
    pred = shot.prediction
    if shot.status != "ok" or pred is None:
        return None
    for key in ("x_cm", "z_cm"):
        v = getattr(pred, key, None)
        x = _number(v)
        if x is None or abs(x) > MAX_POSITION_CM:
            return f"its stored prediction {key} is {str(v)[:40]}, not a usable position"
    m = shot.measured
    for key in ("x_cm", "z_cm", "error_x_cm", "error_z_cm", "y_m"):
        v = getattr(m, key, None) if m is not None else None
        if v is not None:
            x = _number(v)
            if x is None or abs(x) > MAX_POSITION_CM:
                return f"its stored measured {key} is {str(v)[:40]}, not a usable position"
    plane = getattr(pred, "plane_y_m", None)
    if plane is not None and (_number(plane) is None or abs(_number(plane)) > MAX_POSITION_CM):
        return f"its stored target plane y is {str(plane)[:40]}"
    try:
        tgt = session.target(shot.target)
    except PuckappError:
        return f"its session {session.id} has no target '{shot.target}'"
    if not _target_usable(tgt.diameter_m, tgt.height_m):
        return (f"its target '{tgt.name}' has a stored diameter {tgt.diameter_m!r} m and height "
                f"{tgt.height_m!r} m, outside 1 cm-10 m and 0-5 m")
    return None


def _target_usable(diameter, height) -> bool:
    d, h = _number(diameter), _number(height)
    return d is not None and h is not None and 0.01 <= d <= 10.0 and 0 < h <= 5.0


def _warn_unusable(shot, why: str) -> None:
    import warnings

    from puckapp.errors import PuckappWarning

    warnings.warn(PuckappWarning(f"shot {shot.id} ({shot.original_name}, player {shot.player}): {why}; it is "
                                 f"left out of the report"), stacklevel=4)


def _point(shot, player, session, warned: set | None = None) -> ShotPoint | None:
    """A stored ok shot as a ShotPoint (impact and measured position relative to the target centre);
    None, with one warning naming the shot (once per `warned` set), when a stored value is unusable."""
    pred = shot.prediction
    if shot.status != "ok" or pred is None:
        return None
    why = unusable(shot, session)
    if why is not None:
        if warned is None or shot.id not in warned:
            _warn_unusable(shot, why)
            if warned is not None:
                warned.add(shot.id)
        return None
    tgt = session.target(shot.target)
    m = shot.measured
    # The report's validation takes the impact as E, so a measurement counts only when it was taken
    # on the target plane itself (as every import does; `analyze --evaluate-at` may differ).
    plane = pred.plane_y_m
    same_plane = m is None or plane is None or m.y_m is None or abs(m.y_m - plane) < 1e-3
    has_m = (m is not None and _number(m.x_cm) is not None and _number(m.z_cm) is not None
             and _number(m.error_x_cm) is not None and same_plane)
    speed = _number(shot.launch.speed_mps) if shot.launch is not None else None
    return ShotPoint(
        shot_type=shot.shot_type, target=shot.target, x_m=pred.x_cm / 100.0, z_m=pred.z_cm / 100.0,
        speed_mps=float("nan") if speed is None else speed,
        target_diameter_m=tgt.diameter_m, target_height_m=tgt.height_m, player=player.name,
        handedness=player.hand, session_date=session.date,
        measured_x_m=m.x_cm / 100.0 if has_m else None,
        measured_z_m=m.z_cm / 100.0 if has_m else None,
        evaluation_y_m=m.y_m if has_m else None,
        sigma_x_m=_cm_to_m(pred.sigma_x_cm), sigma_z_m=_cm_to_m(pred.sigma_z_cm),
        sigma_corr=_finite_or_none(pred.corr),
        spin_rps=_nan_or(shot.launch.spin_rps), aoa_deg=_nan_or(shot.launch.aoa_deg),
        plane_y_m=_finite_or_none(plane), session_id=session.id, model=_model_of(shot))


def _model_of(shot) -> str:
    """model_text of one shot, computed once per distinct set of model options."""
    import json

    key = json.dumps(shot.model_options or {}, sort_keys=True, default=str)
    if key not in _MODEL_TEXT:
        _MODEL_TEXT[key] = model_text([shot])
    return _MODEL_TEXT[key]


_MODEL_TEXT: dict[str, str] = {}


def _nan_or(v) -> float:
    x = _finite_or_none(v)
    return float("nan") if x is None else x


def _finite_or_none(v) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    import math

    try:
        return float(v) if math.isfinite(v) else None
    except OverflowError:
        return None


def _cm_to_m(v) -> float | None:
    x = _finite_or_none(v)
    return None if x is None or abs(x) > MAX_SIGMA_CM else x / 100.0


def _speed(v) -> float:
    x = _number(v)
    return x if x is not None and 0 <= x <= 1000 else float("nan")


def shot_points(store, *, player=None, session_ids=None, date_from: str | None = None,
                date_to: str | None = None, shots=None, warned: set | None = None) -> list[ShotPoint]:
    """ShotPoints of stored ok shots, filtered by player, sessions and/or a date range
    (shots: already listed Shot rows to use instead of reading them again). A shot whose stored values
    cannot be used is left out with a warning naming it (once per shot id in `warned`, when given)."""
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
    if shots is None:
        shots = list_shots(store, player=who.id if who else None)
    out = []
    for shot in shots:
        if shot.session_id in sessions and (who is None or shot.player_id == who.id):
            p = _point(shot, players[shot.player_id], sessions[shot.session_id], warned)
            if p is not None:
                out.append(p)
    return out


def accuracy_cells(store, player, session_id: int | None = None) -> list[AccuracyCell]:
    """The Appendix B cells of one player (one session, or all of them)."""
    return accuracy_table(shot_points(store, player=player,
                                      session_ids=None if session_id is None else [session_id]))


def default_report_path(player_name: str, player_id: int, scope: str,
                        directory: Path = DEFAULT_REPORT_DIR, *, staff: bool = False) -> Path:
    """reports/<name>_p<id>_<scope>[_staff].pdf (see report.naming)."""
    return Path(directory) / report_filename(player_name, player_id, scope, staff=staff)


def model_text(shots) -> str:
    """One line naming the flight model and options behind these shots' numbers: the calibrated
    model profile (its parameters, when and on which sessions it was fitted), else the default
    model or the options given by hand."""
    from puckapp.physics.params import SCALE_KEYS, spec
    from puckapp.store.profiles import profile_summary

    def one(o: dict) -> str:
        if not o:
            return "puckapp 6-DOF flight model"
        if o.get("profile"):
            sessions = o.get("profile_sessions")
            return ("calibrated model profile " + profile_summary(
                str(o["profile"]), o, o.get("profile_fitted_at"),
                sessions if isinstance(sessions, (list, tuple)) else None, date_text=nice_date))
        if o.get("aero") is False:
            return "puckapp flight model, gravity only (no aerodynamics)"
        coeff = o.get("coefficients_csv") or o.get("coefficients") or "default"
        table = "default coefficient table" if coeff == "default" else \
            f"coefficient table {Path(str(coeff)).name}"
        scales = [f"{k[:2].upper()} \u00d7 {fmt(float(o[k]), 2)}" for k in SCALE_KEYS
                  if isinstance(o.get(k), (int, float)) and o.get(k) != spec(k).default]
        magnus = "Magnus force on" if o.get("magnus") else "Magnus force off"
        plain = table == "default coefficient table" and not o.get("magnus") and not scales
        return (("default model: " if plain else "") + "puckapp 6-DOF flight model, "
                + ", ".join([table, magnus, *scales]))
    kinds = Counter(one(s.model_options or {}) for s in shots)
    if len(kinds) <= 1:
        return next(iter(kinds), one({}))
    return "mixed: " + "; ".join(f"{k} ({plural(n, 'shot')})" for k, n in kinds.most_common())


def _air_line(s) -> str:
    if s.temperature_c is None:
        return ""
    text = (f"{nice_date(s.date)}: {fmt(s.temperature_c, 1)} \u00b0C, {fmt(s.humidity_pct, 0)} % RH, "
            f"{fmt(s.pressure_pa / 100, 0)} hPa")
    if s.air_density:
        text += f", air density {fmt(s.air_density, 3)} kg/m\u00b3"
    return text


def _excluded(shot, session) -> ExcludedShot:
    ok = shot.status == "ok"
    why = unusable(shot, session) if ok else None
    return ExcludedShot(file=clean(shot.original_name or Path(shot.capture_file).name),
                        shot_type=shot.shot_type, target=shot.target, date=session.date,
                        status="no result" if ok else shot.status,
                        reasons=(clean(why) if why else "no impact position stored",) if ok else
                        tuple(clean(r) for r in shot.reasons), shot_id=shot.id)


def zero_shot_message(name: str, excluded: tuple[ExcludedShot, ...], where: str) -> str:
    """Why a report has no numbers: how many shots were left out, and for which reasons."""
    reasons = Counter((e.reasons[0] if e.reasons else e.status) for e in excluded)
    why = "; ".join(f"{plural(n, 'shot')}: {r}" for r, n in reasons.most_common())
    return (f"player '{name}' has no analysed shots in {where}: "
            f"{plural(len(excluded), 'shot')} recorded, none analysed ({why})")


def write_player_report(store, player, session_id: int | None = None, out: str | Path | None = None, *,
                        date_from: str | None = None, date_to: str | None = None,
                        write_pdf: bool = True, page_size: str = "A4", staff: bool = False,
                        directory: str | Path | None = None) -> ReportResult:
    """The report of a player for a session (or a date range / all sessions).

    out: the PDF path (an existing folder puts the default name in it); default
    <directory or reports>/<name>_p<id>_<scope>[_staff].pdf. staff adds the staff pages.
    """
    from puckapp.store import get_player, get_session, list_sessions, list_shots

    who = get_player(store, player)
    stored = _pool_shots(store, who, staff)   # read once: the player's own shots and the pool
    own = [s for s in stored if s.player_id == who.id]
    sessions = report_sessions(store, who, own, session_id, date_from, date_to)
    by_id = {s.id: s for s in sessions}
    warned: set[int] = set()  # one warning per unusable shot, however many views of it the report builds
    points = shot_points(store, player=who.id, session_ids=list(by_id), shots=own, warned=warned)
    mine = [s for s in own if s.session_id in by_id]
    excluded = tuple(_excluded(s, by_id[s.session_id]) for s in mine
                     if s.status != "ok" or s.prediction is None or s.prediction.xz_cm is None
                     or unusable(s, by_id[s.session_id]))
    cells = accuracy_table(points)
    where = f"session {session_id}" if session_id is not None else "the selected sessions"
    message = zero_shot_message(who.name, excluded, where) if not points and excluded else ""
    study = shot_points(store, session_ids=list(by_id), shots=stored, warned=warned)
    pool = pool_of(sessions, study)
    if not write_pdf:
        return ReportResult(None, cells, len(points), len(excluded), staff=staff, message=message,
                            excluded=excluded, pool=pool, study_points=tuple(study),
                            figures=_figures(store, who, sessions, own, points, study, warned))
    if not points and not excluded:
        raise PuckappError(f"player '{who.name}' has no analysed shots in {where} "
                           "(no shots recorded): nothing to report")
    sessions_used = [s for s in sessions if any(x.session_id == s.id for x in mine)]
    used = [s.date for s in sessions_used]
    last = (sessions_used[-1].date, sessions_used[-1].id) if sessions_used else None
    history = shot_points(store, player=who.id, shots=own, warned=warned,
                          session_ids=[s.id for s in list_sessions(store)
                                       if last and (s.date, s.id) <= last])
    targets: dict[str, TargetSpec] = {}
    for s in sessions_used:
        for t in s.targets:
            if _target_usable(t.diameter_m, t.height_m):
                targets.setdefault(t.name, TargetSpec(t.name, t.diameter_m, t.height_m))
    shown = tuple(t for name, t in targets.items()
                  if any(p.target == name for p in points)) if points else tuple(targets.values())
    facility = ", ".join(dict.fromkeys(clean(s.facility) for s in sessions_used if s.facility))
    air = tuple(a for a in (_air_line(s) for s in sessions_used) if a)
    label = scope_label(session_id, [sessions[0].date] if session_id is not None else sorted(set(used)))
    if session_id is not None:
        scope_words = f"session {session_id}, {nice_date(sessions[0].date)}"
    elif len(used) > 1:
        ids = " and ".join(", ".join(str(s.id) for s in sessions_used).rsplit(", ", 1))
        scope_words = (f"{nice_date(used[0])} \u2013 {nice_date(used[-1])} "
                       f"({plural(len(used), 'session')}: {ids})")
    else:
        scope_words = (f"session {sessions_used[0].id}, {nice_date(used[0])}" if used
                       else "all sessions")
    kind = "staff" if staff else "player"
    data = ReportData(player=who.name, player_id=who.id, points=tuple(points), handedness=who.hand,
                      sessions=tuple(used), facility=facility, air_conditions=air, targets=shown,
                      study_points=tuple(study) if study else None, history=tuple(history),
                      pool_text=pool.text if pool else "",
                      excluded=excluded,
                      model=model_text([s for s in mine if s.status == "ok"]),
                      scope=scope_words[0].upper() + scope_words[1:], staff=staff,
                      page_size=page_size, keywords=identity_text(who.id, label, kind))
    path = _target_path(out, directory, who, label, staff)
    replaced = _check_overwrite(path, data.keywords, explicit=bool(out) and not Path(out).is_dir())
    _write_atomically(path, lambda tmp: write_report(data, tmp))
    return ReportResult(path, cells, len(points), len(excluded), replaced, staff, message, excluded,
                        pool=pool, study_points=tuple(study),
                        figures=player_figures(points, history, study))


def _write_atomically(path: Path, write) -> None:
    """write(tmp) a PDF beside path, then rename it into place: a failed write leaves no half file."""
    if not path.parent.exists():
        try:
            path.parent.mkdir(parents=True)
        except OSError as exc:
            raise PuckappError(f"{path}: cannot create folder {path.parent}: {exc.strerror or exc}") from None
    tmp = path.with_name(f".puckapp-report-{os.getpid()}-{uuid.uuid4().hex[:8]}.part")
    try:
        write(tmp)
        try:
            tmp.replace(path)
        except OSError as exc:
            raise PuckappError(f"{path}: cannot write report: {exc.strerror or exc}") from None
    finally:
        tmp.unlink(missing_ok=True)


def _target_path(out, directory, who, label: str, staff: bool) -> Path:
    if out:
        p = Path(out)
        if p.is_dir() or str(out).endswith(("/", os.sep)):
            return default_report_path(who.name, who.id, label, p, staff=staff)
        if len(p.name.encode("utf-8")) > 255:
            raise PuckappError(f"{p.name[:40]}...: file name too long (at most 255 bytes)")
        return p
    return default_report_path(who.name, who.id, label,
                               Path(directory) if directory else DEFAULT_REPORT_DIR, staff=staff)


def _check_overwrite(path: Path, identity: str, *, explicit: bool) -> bool:
    """True when path exists and will be replaced: the same report, or (explicit: the user named
    the file) any file that is not a puckapp report. PuckappError for another report."""
    if not path.exists():
        return False
    if path.is_dir():
        raise PuckappError(f"{path}: is a folder, not a report file")
    found = report_identity(path)
    if found is not None and found != identity:
        raise PuckappError(f"{path}: holds another report ({found.removeprefix('puckapp-report ')}); "
                           "not overwritten: choose another --out or remove that file")
    if found is None and not explicit:
        raise PuckappError(f"{path}: exists and is not a puckapp report; not overwritten: "
                           "remove it or name it with --out")
    return True


def write_session_report(store, session_id: int, out: str | Path | None = None, *, page_size: str = "A4",
                         directory: str | Path | None = None, write_pdf: bool = True) -> SessionReportResult:
    """The session summary: a staff report of one session with every player on it (see session_pdf).

    out: the PDF path (an existing folder puts the default name in it); default
    <directory or reports>/Session_s<id>_<date>_summary.pdf. An existing file is replaced only by the
    same report."""
    from puckapp.report.naming import safe_component
    from puckapp.report.session_pdf import player_row, write_session_pdf
    from puckapp.store import get_session, list_players, list_shots
    from puckapp.store.players import name_sort_key

    session = get_session(store, session_id)
    players = {p.id: p for p in list_players(store)}
    shots = list_shots(store, session.id)
    if not shots:
        raise PuckappError(f"session {session.id} has no shots yet: nothing to report")
    points = shot_points(store, session_ids=[session.id], shots=shots)
    ids = sorted({s.player_id for s in shots},
                 key=lambda i: (name_sort_key(players[i].name), i))
    not_ok = [s for s in shots if s.status != "ok" or s.prediction is None or s.prediction.xz_cm is None
              or unusable(s, session)]
    rows = tuple(player_row(players[i].name, players[i].hand, [p for p in points if p.player == players[i].name],
                            sum(s.player_id == i for s in not_ok)) for i in ids)
    excluded = tuple((s.player, f"{s.original_name} (shot {s.id})", s.shot_type, s.target, s.status,
                      "; ".join(_excluded(s, session).reasons) or "–") for s in not_ok)
    if not write_pdf:
        return SessionReportResult(None, rows, len(points), len(excluded))
    label = f"s{session.id}_{session.date}"
    name = f"Session_{safe_component(label)}_summary.pdf"
    if out:
        p = Path(out)
        path = p / name if (p.is_dir() or str(out).endswith(("/", os.sep))) else p
    else:
        path = Path(directory or DEFAULT_REPORT_DIR) / name
    identity = identity_text(0, label, "session")   # player 0: every player of the session
    replaced = _check_overwrite(path, identity, explicit=bool(out) and not Path(out).is_dir())
    targets = tuple(TargetSpec(t.name, t.diameter_m, t.height_m) for t in session.targets
                    if any(p.target == t.name for p in points)) or tuple(
        TargetSpec(t.name, t.diameter_m, t.height_m) for t in session.targets
        if _target_usable(t.diameter_m, t.height_m))
    line = f"session {session.id}, {nice_date(session.date)}"
    pooled = tuple(points)
    data = ReportData(player="", points=pooled, sessions=(session.date,), facility=clean(session.facility),
                      air_conditions=tuple(a for a in (_air_line(session),) if a), targets=targets,
                      study_points=pooled, model=model_text([s for s in shots if s.status == "ok"]),
                      scope=line[0].upper() + line[1:], staff=True, page_size=page_size,
                      title="Session Accuracy Report", keywords=identity,
                      pool_text=pool_of([session], pooled).text)
    _write_atomically(path, lambda tmp: write_session_pdf(data, rows, excluded, tmp, session_line=data.scope,
                                                          n_players=len(ids)))
    return SessionReportResult(path, rows, len(points), len(excluded), replaced)
