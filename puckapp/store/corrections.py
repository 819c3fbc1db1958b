"""Correcting stored data: move shots to another player / session / shot type / target, exclude and
include them by hand, delete them, undo the last import, edit a session's setup.

Every function is one transaction with its audit-log entry: it either changes everything it was
asked to or nothing (an unknown id, a target the session lacks or an unknown player is a
PuckappError before anything is written). A change that moves predictions (another session or
target, a new reference marker, air density or target offset) re-analyses the shot from its stored
capture copy with the new setup, inside the same transaction.
"""

from __future__ import annotations

import dataclasses
import math
import uuid
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from puckapp.errors import PuckappError, StoreConflict
from puckapp.store import audit
from puckapp.store.batches import Batch, get_batch, last_batch
from puckapp.store.db import Store, utc_now
from puckapp.store.models import (
    Session,
    Shot,
    Target,
    TargetSpec,
    check_conditions,
    check_date,
    check_density,
    check_name,
    check_shot_type,
    check_target_spec,
    check_text,
    MAX_NAME_CHARS,
)
from puckapp.store.players import get_player
from puckapp.store.records import stored
from puckapp.store.sessions import create_session, get_session, shots_per_target
from puckapp.store.sidecar import refresh_sidecars, session_shot_ids
from puckapp.store.shots import _delete_shot_rows, _unlink_captures, capture_path_for, get_shot, update_shot_results

DensityFn = Callable[[float, float, float], float]


def _default_rho() -> float:
    from puckapp.physics import ModelParams

    return float(ModelParams().rho)


def effective_density(session: Session) -> tuple[float, bool]:
    """(the air density the model uses for this session, True if it is the default 1.29 kg/m^3)."""
    if session.air_density is not None:
        return float(session.air_density), False
    return _default_rho(), True


def _ids(shot_ids: Iterable[int]) -> list[int]:
    out: list[int] = []
    for i in shot_ids:
        try:
            n = int(i)
        except (TypeError, ValueError):
            raise PuckappError(f"shot id must be a whole number, got {i!r}") from None
        if n not in out:
            out.append(n)
    if not out:
        raise PuckappError("give at least one shot id")
    return out


def get_shots(store: Store, shot_ids: Iterable[int]) -> list[Shot]:
    """The shots, or one PuckappError naming every unknown id."""
    ids = _ids(shot_ids)
    found, missing = [], []
    for i in ids:
        try:
            found.append(get_shot(store, i))
        except PuckappError:
            missing.append(i)
    if missing:
        raise PuckappError(("no shot " if len(missing) == 1 else "no shots ") + ", ".join(map(str, missing)))
    return found


def _id_list(ids: Sequence[int]) -> str:
    return ("shot " if len(ids) == 1 else "shots ") + ", ".join(map(str, ids))


def _snapshot(shot: Shot) -> dict[str, Any]:
    """The fields of a shot an audit entry records before and after a change."""
    return {"player": shot.player, "session_id": shot.session_id, "target": shot.target,
            "shot_type": shot.shot_type, "status": shot.status, "manual_exclusion": shot.manual_exclusion,
            "prediction": stored(shot.prediction), "file": shot.original_name}


# ---------------------------------------------------------------------------- re-analysis

def reanalyse(store: Store, shot: Shot, session: Session, target: Target | TargetSpec,
              options=None) -> dict[str, Any]:
    """The analysis record (add_shot keys) of a stored shot's capture copy under another setup.

    Uses `options` (ModelOptions), else the shot's stored model options, at the session's air
    density; pure apart from reading the capture copy. PuckappError names the shot when its capture
    cannot be analysed.
    """
    from puckapp.capture.analyze import AnalysisOptions, analyze_capture
    from puckapp.store.importer import ModelOptions, analysis_record

    path = capture_path_for(store, shot)
    if not path.is_file():
        raise PuckappError(f"shot {shot.id}: its stored capture {shot.capture_file} is missing, "
                           "so it cannot be analysed again")
    if options is None:
        options = ModelOptions.from_json(shot.model_options or {})
    params = options.params(session.air_density)
    analysis = AnalysisOptions(target_offset=tuple(target.offset), reference_marker=session.reference_marker,
                               target_diameter_m=target.diameter_m, target_height_m=target.height_m)
    try:
        res = analyze_capture(path, analysis, params)
    except PuckappError as exc:
        raise PuckappError(f"shot {shot.id} ({shot.original_name}): {exc}") from None
    record = analysis_record(res)
    record["model_options"] = options.to_json(params.rho)
    return record


def _store_record(store: Store, shot_id: int, record: dict[str, Any]) -> None:
    record = dict(record)
    options = record.pop("model_options")
    record.pop("format", None)  # the capture's format does not change
    update_shot_results(store, shot_id, record, options)


# ---------------------------------------------------------------------------------- shots

@dataclass(frozen=True)
class MoveResult:
    shots: tuple[Shot, ...]
    reanalysed: int
    summary: str


def move_shots(store: Store, shot_ids: Iterable[int], *, player: str | int | None = None,
               session_id: int | None = None, shot_type: str | None = None,
               target: str | None = None) -> MoveResult:
    """Reassign shots; a new session or target re-analyses them (the target centre moves).

    With a new session and no target, each shot keeps its target's name, which the new session must
    have. Nothing is written unless every shot can be moved.
    """
    if player is None and session_id is None and shot_type is None and target is None:
        raise PuckappError("nothing to change: give a player, session, shot type and/or target")
    with store.transaction() as conn:
        shots = get_shots(store, shot_ids)
        who = get_player(store, player) if player is not None else None
        kind = check_shot_type(shot_type) if shot_type is not None else None
        dest = get_session(store, session_id) if session_id is not None else None
        sessions: dict[int, Session] = {}
        plans = []
        for s in shots:
            sess = dest or sessions.setdefault(s.session_id, get_session(store, s.session_id))
            tgt = sess.target(target if target is not None else s.target)
            refly = sess.id != s.session_id or tgt.id != s.target_id
            options = None
            if sess.id != s.session_id:
                src = sessions.setdefault(s.session_id, get_session(store, s.session_id))
                if src.profile_id != sess.profile_id:  # the other session's model profile applies
                    from puckapp.store.importer import session_model

                    options = session_model(store, sess)
            record = reanalyse(store, s, sess, tgt, options) if refly else None
            plans.append((s, sess, tgt, record))
        for s, sess, tgt, record in plans:
            conn.execute("UPDATE shots SET player_id = ?, session_id = ?, target_id = ?, shot_type = ?,"
                         " updated_at = ? WHERE id = ?",
                         (who.id if who else s.player_id, sess.id, tgt.id, kind or s.shot_type, utc_now(), s.id))
            if record is not None:
                _store_record(store, s.id, record)
        after = [get_shot(store, s.id) for s in shots]
        parts = []
        for label, key in (("player", "player"), ("session", "session_id"), ("shot type", "shot_type"),
                           ("target", "target")):
            olds = sorted({str(getattr(b, key)) for b, a in zip(shots, after) if getattr(b, key) != getattr(a, key)})
            if olds:
                parts.append(f"{label} {', '.join(olds)} → {getattr(after[0], key)}")
        n_refly = sum(p[3] is not None for p in plans)
        ids = [s.id for s in shots]
        summary = (f"moved {_id_list(ids)}: " + ("; ".join(parts) if parts else "no change")
                   + (f" (re-analysed {n_refly})" if n_refly else ""))
        audit.record(conn, "shot.move", "shot", ids, summary,
                     {"before": {str(b.id): _snapshot(b) for b in shots},
                      "after": {str(a.id): _snapshot(a) for a in after}, "reanalysed": n_refly})
    refresh_sidecars(store, [a.id for a in after])
    return MoveResult(tuple(after), n_refly, summary)


def exclude_shots(store: Store, shot_ids: Iterable[int], reason: str) -> list[Shot]:
    """Exclude shots by hand with the staff's reason (kept apart from the automatic reasons)."""
    why = check_name(reason, "exclusion reason")
    with store.transaction() as conn:
        shots = get_shots(store, shot_ids)
        bad = [s.id for s in shots if s.status == "error"]
        if bad:
            raise PuckappError(f"{_id_list(bad)} could not be analysed (status error); delete instead")
        now = utc_now()
        for s in shots:
            conn.execute("UPDATE shots SET manual_exclusion = ?, manual_excluded_at = ?, status = 'excluded',"
                         " updated_at = ? WHERE id = ?", (why, now, now, s.id))
        ids = [s.id for s in shots]
        audit.record(conn, "shot.exclude", "shot", ids, f"excluded {_id_list(ids)} by staff: {why}",
                     {"reason": why, "before": {str(s.id): _snapshot(s) for s in shots}})
        out = [get_shot(store, i) for i in ids]
    refresh_sidecars(store, ids)
    return out


def include_shots(store: Store, shot_ids: Iterable[int]) -> list[Shot]:
    """Lift the staff's exclusion; the shot returns to what the analysis said (ok, or its reasons)."""
    with store.transaction() as conn:
        shots = get_shots(store, shot_ids)
        for s in shots:
            if not s.excluded_by_staff:
                why = ("; ".join(s.exclusions) if s.exclusions else f"its status is {s.status}")
                raise PuckappError(f"shot {s.id} is not excluded by staff ({why}); "
                                   "only a staff exclusion can be lifted")
        now = utc_now()
        for s in shots:
            conn.execute("UPDATE shots SET manual_exclusion = NULL, manual_excluded_at = NULL, status = ?,"
                         " updated_at = ? WHERE id = ?", (s.automatic_status, now, s.id))
        ids = [s.id for s in shots]
        after = [get_shot(store, i) for i in ids]
        audit.record(conn, "shot.include", "shot", ids,
                     f"included {_id_list(ids)} again (" + ", ".join(f"{a.id} {a.status}" for a in after) + ")",
                     {"before": {str(s.id): _snapshot(s) for s in shots}})
    refresh_sidecars(store, ids)
    return after


def delete_shots(store: Store, shot_ids: Iterable[int]) -> list[Shot]:
    """Delete shots and their stored capture copies; returns what was deleted."""
    with store.transaction() as conn:
        shots = get_shots(store, shot_ids)
        ids = [s.id for s in shots]
        files = _delete_shot_rows(conn, f"id IN ({', '.join('?' * len(ids))})", tuple(ids))
        audit.record(conn, "shot.delete", "shot", ids,
                     f"deleted {_id_list(ids)} (" + ", ".join(s.original_name for s in shots) + ")",
                     {"deleted": {str(s.id): _snapshot(s) for s in shots}})
    _unlink_captures(store, files)
    return shots


def undo_import(store: Store, batch_id: int | None = None) -> Batch:
    """Delete the shots of an import batch (default: the last one that still has shots)."""
    with store.transaction() as conn:
        batch = last_batch(store) if batch_id is None else get_batch(store, batch_id)
        if batch is None:
            raise PuckappError("no import to undo" if batch_id is None else f"no import batch {batch_id}")
        if batch.undone_at is not None or not batch.shot_ids:
            raise PuckappError(f"import batch {batch.id} has no shots left to undo")
        shots = [get_shot(store, i) for i in batch.shot_ids]
        files = _delete_shot_rows(conn, "batch_id = ?", (batch.id,))
        now = utc_now()
        conn.execute("UPDATE import_batches SET undone_at = ? WHERE id = ?", (now, batch.id))
        audit.record(conn, "import.undo", "shot", batch.shot_ids,
                     f"undid import batch {batch.id} ({batch.source}, {batch.started_at}): deleted "
                     f"{_id_list(batch.shot_ids)}", {"batch_id": batch.id,
                                                      "deleted": {str(s.id): _snapshot(s) for s in shots}})
    _unlink_captures(store, files)
    return dataclasses.replace(batch, undone_at=now)


# ------------------------------------------------------------------------------- sessions

@dataclass(frozen=True)
class TargetChange:
    """An edit of an existing target (by its current name); None keeps a field."""

    name: str
    new_name: str | None = None
    offset: tuple[float, float, float] | None = None
    diameter_m: float | None = None
    height_m: float | None = None


@dataclass(frozen=True)
class SessionEdit:
    """What to change in a session; None (or empty) keeps a field.

    Air: any of temperature / humidity / pressure given is merged with the stored ones and the
    density recomputed (unless `air_density` is given too); `clear_air` removes all four, so the
    model uses its default density. `reference_marker=""` clears it.
    """

    date: str | None = None
    facility: str | None = None
    temperature_c: float | None = None
    humidity_pct: float | None = None
    pressure_pa: float | None = None
    air_density: float | None = None
    clear_air: bool = False
    reference_marker: str | None = None
    notes: str | None = None
    add_targets: tuple[TargetSpec, ...] = ()
    edit_targets: tuple[TargetChange, ...] = ()
    remove_targets: tuple[str, ...] = ()
    profile: str | None = None  # the model profile by name; "default" for the shipped model


@dataclass(frozen=True)
class SessionEditResult:
    session: Session
    changed: tuple[str, ...]  # readable changes ("air density 1.2900 → 1.2500 kg/m^3", ...)
    reanalysed: int  # shots whose results were re-computed
    profile_changed: bool = False  # the model changed: every ok shot was re-analysed with it


def _air_density_fn() -> DensityFn:
    from puckapp.physics import air_density

    return air_density


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, tuple):
        return "(" + ", ".join(f"{x:g}" for x in v) + ")"
    return str(v)


def _new_air(current: Session, edit: SessionEdit, density_fn: DensityFn | None):
    t, rh, p, rho = current.temperature_c, current.humidity_pct, current.pressure_pa, current.air_density
    given = [v is not None for v in (edit.temperature_c, edit.humidity_pct, edit.pressure_pa)]
    if edit.clear_air:
        if any(given) or edit.air_density is not None:
            raise PuckappError("clearing the air conditions and giving new ones at once is ambiguous")
        return None, None, None, None
    if any(given):
        t = edit.temperature_c if edit.temperature_c is not None else t
        rh = edit.humidity_pct if edit.humidity_pct is not None else rh
        p = edit.pressure_pa if edit.pressure_pa is not None else p
        t, rh, p = check_conditions(t, rh, p)
        rho = (check_density(edit.air_density) if edit.air_density is not None
               else check_density((density_fn or _air_density_fn())(t, rh, p)))  # type: ignore[arg-type]
    elif edit.air_density is not None:
        rho = check_density(edit.air_density)
    return t, rh, p, rho


def _new_targets(current: Session, edit: SessionEdit, shots_at: dict[int, int]):
    """(targets after the edit as (id or None, TargetSpec), ids whose offset changed)."""
    by_name = {t.name.casefold(): t for t in current.targets}
    specs: dict[int | None, TargetSpec] = {t.id: TargetSpec(t.name, t.offset, t.diameter_m, t.height_m)
                                           for t in current.targets}
    for name in edit.remove_targets:
        t = by_name.get(name.strip().casefold())
        if t is None:
            current.target(name)  # raises, naming the session's targets
        assert t is not None
        if shots_at.get(t.id):
            raise PuckappError(f"target '{t.name}' of session {current.id} has {shots_at[t.id]} shot(s): "
                               "move or delete them first")
        specs.pop(t.id, None)
    moved: set[int] = set()
    for ch in edit.edit_targets:
        t = by_name.get(ch.name.strip().casefold())
        if t is None:
            current.target(ch.name)  # raises, naming the session's targets
        assert t is not None
        if t.id not in specs:
            raise PuckappError(f"target '{t.name}' is removed in the same edit")
        old = specs[t.id]
        new = check_target_spec(TargetSpec(ch.new_name if ch.new_name is not None else old.name,
                                           ch.offset if ch.offset is not None else old.offset,
                                           ch.diameter_m if ch.diameter_m is not None else old.diameter_m,
                                           ch.height_m if ch.height_m is not None else old.height_m))
        if tuple(new.offset) != tuple(old.offset):
            moved.add(t.id)
        specs[t.id] = new
    added = [check_target_spec(s) for s in edit.add_targets]
    out = list(specs.items()) + [(None, s) for s in added]
    names = [s.name.casefold() for _, s in out]
    dupes = sorted({s.name for _, s in out if names.count(s.name.casefold()) > 1})
    if dupes:
        raise PuckappError("target names must be unique in a session; repeated: " + ", ".join(dupes))
    if not out:
        raise PuckappError(f"session {current.id} needs at least one target")
    return out, moved


MAX_ATTEMPTS = 3  # computations redone when what they were based on changed before they could be written
# Tests set this to run something (another process's write) while a re-analysis is being computed.
_test_hook: Callable[[str], None] | None = None


@dataclass(frozen=True)
class _Snapshot:
    """What a session's re-analysis is computed from: the session, its shot counts, shots and model."""

    session: Session
    counts: dict[int, int]
    shots: tuple[Shot, ...]
    profile: Any


_NO_PROFILE, _SESSION_PROFILE = object(), object()


def _session_snapshot(store: Store, session_id: int, profile_name: Any = _NO_PROFILE) -> _Snapshot:
    """profile_name: a profile's name (or 'default'), _SESSION_PROFILE (the session's), or _NO_PROFILE."""
    from puckapp.store.profiles import get_profile, resolve_profile
    from puckapp.store.shots import list_shots

    session = get_session(store, session_id)
    profile = None
    if profile_name is _SESSION_PROFILE:
        profile = get_profile(store, int(session.profile_id)) if session.profile_id is not None else None
    elif profile_name is not _NO_PROFILE:
        profile = resolve_profile(store, profile_name)
    return _Snapshot(session, shots_per_target(store, session.id), tuple(list_shots(store, session.id)), profile)


def _compute_then_write(store: Store, session_id: int, compute: Callable[[_Snapshot], Any],
                        write: Callable[[Any, Any], Any], what: str, profile_name: Any = _NO_PROFILE) -> Any:
    """Run `compute(snapshot)` (the long work: re-analysing captures) outside any write transaction,
    then `write(conn, plan)` in a short one, after checking under the write lock that the session,
    its shots and its model are still those the plan was computed from. If another process changed
    them meanwhile the plan is computed again (MAX_ATTEMPTS in all), then StoreConflict: nothing written."""
    for _ in range(MAX_ATTEMPTS):
        snap = _session_snapshot(store, session_id, profile_name)
        plan = compute(snap)
        if _test_hook is not None:
            _test_hook("computed")
        with store.transaction() as conn:
            if _session_snapshot(store, session_id, profile_name) != snap:
                continue
            return write(conn, plan)
    raise StoreConflict(f"{what}: session {session_id} or its shots kept changing in another process while "
                        f"they were re-analysed ({MAX_ATTEMPTS} attempts); nothing was changed, run it again")


@dataclass(frozen=True)
class _EditPlan:
    cur: Session
    changed: tuple[str, ...]
    values: tuple[Any, ...]  # date, facility, temperature, humidity, pressure, air density, marker, notes, profile id
    targets: tuple[tuple[int | None, TargetSpec], ...]
    profile_changed: bool
    records: dict[int, dict[str, Any]]


def edit_session(store: Store, session_id: int, edit: SessionEdit, *,
                 density_fn: DensityFn | None = None) -> SessionEditResult:
    """Change a session's date, facility, air, reference marker, notes and targets in one transaction.

    When the change moves predictions (air density used, reference marker, a target's offset), the
    affected shots are re-analysed from their captures with the new setup; `reanalysed` says how many.
    The re-analysis runs before the write transaction, so other processes (a watch import) can write
    meanwhile; the write checks that nothing it was based on changed (see _compute_then_write).
    """
    def compute(snap: _Snapshot) -> _EditPlan:
        cur, shots_at = snap.session, snap.counts
        day = check_date(edit.date) if edit.date is not None else cur.date
        facility = check_text(edit.facility, "facility", MAX_NAME_CHARS) if edit.facility is not None else cur.facility
        t, rh, p, rho = _new_air(cur, edit, density_fn)
        marker = cur.reference_marker
        if edit.reference_marker is not None:
            marker = check_name(edit.reference_marker, "reference marker") if edit.reference_marker.strip() else None
        notes = check_text(edit.notes, "notes") if edit.notes is not None else cur.notes
        targets, moved = _new_targets(cur, edit, shots_at)

        model = snap.profile if edit.profile is not None else None
        profile_id = (model.id if model else None) if edit.profile is not None else cur.profile_id
        profile_changed = profile_id != cur.profile_id

        changed: list[str] = []
        for label, old, new in (("date", cur.date, day), ("facility", cur.facility, facility),
                                ("temperature °C", cur.temperature_c, t), ("humidity %", cur.humidity_pct, rh),
                                ("pressure Pa", cur.pressure_pa, p), ("air density kg/m³", cur.air_density, rho),
                                ("reference marker", cur.reference_marker, marker), ("notes", cur.notes, notes)):
            if old != new:
                changed.append(f"{label} {_fmt(old)} → {_fmt(new)}")
        if profile_changed:
            changed.append(f"model profile {cur.profile or 'default'} → {model.name if model else 'default'}")
        old_targets = {x.id: x for x in cur.targets}
        for tid, spec in targets:
            if tid is None:
                changed.append(f"target {spec.name} added at c = {_fmt(tuple(spec.offset))} m")
                continue
            o = old_targets[tid]
            for label, a, b in (("name", o.name, spec.name), ("offset c", tuple(o.offset), tuple(spec.offset)),
                                ("diameter m", o.diameter_m, spec.diameter_m), ("height m", o.height_m, spec.height_m)):
                if a != b:
                    changed.append(f"target {o.name} {label} {_fmt(a)} → {_fmt(b)}")
        kept = {tid for tid, _ in targets}
        for tid, o in old_targets.items():
            if tid not in kept:
                changed.append(f"target {o.name} removed")
        records: dict[int, dict[str, Any]] = {}
        if changed:
            # The session as it will be, to re-analyse with (the write stores the same values).
            new = dataclasses.replace(cur, temperature_c=t, humidity_pct=rh, pressure_pa=p, air_density=rho,
                                      reference_marker=marker)
            old_rho, new_rho = effective_density(cur)[0], effective_density(new)[0]
            everything = marker != cur.reference_marker or not math.isclose(old_rho, new_rho, rel_tol=0, abs_tol=1e-12)
            # A new model re-analyses every analysed shot with it (excluded shots have no prediction to move).
            todo = [s for s in snap.shots if everything or s.target_id in moved
                    or (profile_changed and s.status == "ok")]
            by_id = {tid: spec for tid, spec in targets if tid is not None}
            options = None
            if profile_changed:
                from puckapp.store.importer import ModelOptions

                options = model.model_options() if model else ModelOptions()
            records = {s.id: reanalyse(store, s, new, by_id[s.target_id], options) for s in todo}
        return _EditPlan(cur, tuple(changed), (day, facility, t, rh, p, rho, marker, notes, profile_id),
                         tuple(targets), profile_changed, records)

    def write(conn, plan: _EditPlan) -> SessionEditResult:
        cur, changed, targets = plan.cur, list(plan.changed), plan.targets
        day, facility, t, rh, p, rho, marker, notes, profile_id = plan.values
        if not changed:
            return SessionEditResult(cur, (), 0)
        old_targets = {x.id: x for x in cur.targets}
        kept = {tid for tid, _ in targets}
        conn.execute("UPDATE sessions SET date = ?, facility = ?, temperature_c = ?, humidity_pct = ?,"
                     " pressure_pa = ?, air_density = ?, reference_marker = ?, notes = ?, profile_id = ?"
                     " WHERE id = ?", (day, facility, t, rh, p, rho, marker, notes, profile_id, cur.id))
        for tid in old_targets:
            if tid not in kept:
                conn.execute("DELETE FROM targets WHERE id = ?", (tid,))
        # Renames may swap names: park the kept ones on unique temporary names first.
        park = uuid.uuid4().hex
        for tid, spec in targets:
            if tid is not None:
                conn.execute("UPDATE targets SET name = ? WHERE id = ?", (f"{park}-{tid}", tid))
        for tid, spec in targets:
            if tid is None:
                conn.execute("INSERT INTO targets (session_id, name, dx, dy, dz, diameter_m, height_m) "
                             "VALUES (?, ?, ?, ?, ?, ?, ?)", (cur.id, spec.name, *spec.offset, spec.diameter_m,
                                                              spec.height_m))
            else:
                conn.execute("UPDATE targets SET name = ?, dx = ?, dy = ?, dz = ?, diameter_m = ?, height_m = ?"
                             " WHERE id = ?", (spec.name, *spec.offset, spec.diameter_m, spec.height_m, tid))
        new = get_session(store, cur.id)
        for shot_id, record in plan.records.items():
            _store_record(store, shot_id, record)
        todo = list(plan.records)
        summary = (f"edited session {cur.id}: " + "; ".join(changed)
                   + (f" (re-analysed {len(todo)} shot(s))" if todo else ""))
        audit.record(conn, "session.edit", "session", [cur.id], summary,
                     {"before": cur.to_dict(), "after": new.to_dict(), "changes": changed,
                      "reanalysed": todo})
        new = get_session(store, cur.id)
        return SessionEditResult(new, tuple(changed), len(todo), plan.profile_changed)

    result = _compute_then_write(store, session_id, compute, write, "session edit",
                                 _NO_PROFILE if edit.profile is None else edit.profile)
    refresh_sidecars(store, session_shot_ids(store, session_id))
    return result


def new_session_like(store: Store, like_id: int, *, date: str, facility: str | None = None,
                     notes: str = "", targets: Sequence[TargetSpec] | None = None,
                     **overrides: Any) -> Session:
    """A new session with the setup of session `like_id` (facility, air, reference marker, targets,
    model profile).

    `overrides` may set temperature_c, humidity_pct, pressure_pa, air_density, reference_marker and
    profile (a name, or 'default' for the default model).
    """
    src = get_session(store, like_id)
    air = {k: getattr(src, k) for k in ("temperature_c", "humidity_pct", "pressure_pa", "air_density")}
    if any(overrides.get(k) is not None for k in ("temperature_c", "humidity_pct", "pressure_pa")):
        air = {k: overrides.get(k) for k in ("temperature_c", "humidity_pct", "pressure_pa")}
        air["air_density"] = overrides.get("air_density")
    elif overrides.get("air_density") is not None:
        air = {"temperature_c": None, "humidity_pct": None, "pressure_pa": None,
               "air_density": overrides["air_density"]}
    specs = list(targets) if targets else [TargetSpec(t.name, t.offset, t.diameter_m, t.height_m)
                                           for t in src.targets]
    marker = overrides.get("reference_marker", src.reference_marker)
    profile = overrides["profile"] if overrides.get("profile") is not None else src.profile_id
    return create_session(store, date=date, facility=src.facility if facility is None else facility,
                          density_fn=_air_density_fn() if air["air_density"] is None else None,
                          reference_marker=marker, notes=notes, targets=specs, like=src.id,
                          profile=profile, **air)


def apply_session_model(store: Store, session_id: int, *, why: str = "its model profile changed") -> int:
    """Re-analyse a session's analysed (ok) shots from their captures with the session's model
    (after its profile was replaced by a new calibration); returns how many. The captures are
    analysed outside the write transaction, written in one short one (see _compute_then_write)."""
    from puckapp.store.importer import ModelOptions

    def compute(snap: _Snapshot):
        session = snap.session
        options = snap.profile.model_options() if snap.profile is not None else ModelOptions()
        by_id = {t.id: t for t in session.targets}
        todo = [s for s in snap.shots if s.status == "ok"]
        return session, options, {s.id: reanalyse(store, s, session, by_id[s.target_id], options) for s in todo}

    def write(conn, plan) -> int:
        session, options, records = plan
        for shot_id, record in records.items():
            _store_record(store, shot_id, record)
        if records:
            audit.record(conn, "session.model", "session", [session.id],
                         f"re-analysed {len(records)} shot(s) of session {session.id} with {options.label()}: {why}",
                         {"reanalysed": list(records), "profile": options.profile})
        return len(records)

    n = _compute_then_write(store, session_id, compute, write, "re-analysis with the session's model",
                            _SESSION_PROFILE)
    refresh_sidecars(store, session_shot_ids(store, session_id))
    return n
