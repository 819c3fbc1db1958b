"""Sessions (date, facility, air conditions and density) and their target setups (thesis Appendix C)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store import audit
from puckapp.store.db import Store, next_id, utc_now
from puckapp.store.models import (
    Session,
    Target,
    TargetSpec,
    check_conditions,
    check_date,
    check_density,
    check_name,
    check_target_spec,
    check_text,
    MAX_NAME_CHARS,
)

DensityFn = Callable[[float, float, float], float]  # (temp_c, rh_pct, pressure_pa) -> kg/m^3

_SELECT = """SELECT s.id, s.date, s.facility, s.temperature_c, s.humidity_pct, s.pressure_pa,
                    s.air_density, s.reference_marker, s.notes, s.created_at,
                    (SELECT count(*) FROM shots x WHERE x.session_id = s.id) AS n_shots,
                    s.profile_id, p.name AS profile
             FROM sessions s LEFT JOIN profiles p ON p.id = s.profile_id"""


def _targets(store: Store, session_id: int) -> tuple[Target, ...]:
    rows = store.conn.execute(
        "SELECT id, session_id, name, dx, dy, dz, diameter_m, height_m FROM targets "
        "WHERE session_id = ? ORDER BY id", (session_id,))
    return tuple(Target(id=r["id"], session_id=r["session_id"], name=r["name"],
                        offset=(r["dx"], r["dy"], r["dz"]), diameter_m=r["diameter_m"],
                        height_m=r["height_m"]) for r in rows)


def _row(store: Store, r: Mapping[str, Any]) -> Session:
    return Session(id=r["id"], date=r["date"], facility=r["facility"], temperature_c=r["temperature_c"],
                   humidity_pct=r["humidity_pct"], pressure_pa=r["pressure_pa"], air_density=r["air_density"],
                   reference_marker=r["reference_marker"], notes=r["notes"], created_at=r["created_at"],
                   n_shots=int(r["n_shots"]), targets=_targets(store, r["id"]), profile_id=r["profile_id"],
                   profile=r["profile"])


def list_sessions(store: Store) -> list[Session]:
    """All sessions, newest date first, with their targets and shot counts."""
    rows = store.conn.execute(_SELECT + " ORDER BY s.date DESC, s.id DESC").fetchall()
    return [_row(store, r) for r in rows]


def get_session(store: Store, session_id: int | Session) -> Session:
    """A session by id; PuckappError 'no session N' if there is none."""
    sid = session_id.id if isinstance(session_id, Session) else session_id
    try:
        sid = int(sid)
    except (TypeError, ValueError):
        raise PuckappError(f"session id must be a whole number, got {session_id!r}") from None
    row = store.conn.execute(_SELECT + " WHERE s.id = ?", (sid,)).fetchone()
    if row is None:
        raise PuckappError(f"no session {sid}")
    return _row(store, row)


def get_target(store: Store, session_id: int | Session, name: str) -> Target:
    """The target `name` of a session; 'session 3 has no target 'far'; its targets: near' if missing."""
    return get_session(store, session_id).target(name)


def _insert_target(store: Store, session_id: int, spec: TargetSpec) -> None:
    spec = check_target_spec(spec)
    clash = store.conn.execute("SELECT name FROM targets WHERE session_id = ? AND lower(name) = lower(?)",
                               (session_id, spec.name)).fetchone()
    if clash:
        raise PuckappError(f"session {session_id} already has a target '{clash['name']}'")
    store.conn.execute(
        "INSERT INTO targets (session_id, name, dx, dy, dz, diameter_m, height_m) VALUES (?, ?, ?, ?, ?, ?, ?)",
        (session_id, spec.name, *spec.offset, spec.diameter_m, spec.height_m))


def create_session(store: Store, *, date: str, facility: str = "",
                   temperature_c: float | None = None, humidity_pct: float | None = None,
                   pressure_pa: float | None = None, air_density: float | None = None,
                   density_fn: DensityFn | None = None, reference_marker: str | None = None,
                   notes: str = "", targets: Sequence[TargetSpec] = (), like: int | None = None,
                   profile: str | int | None = None) -> Session:
    """Create a session with its targets in one transaction.

    Conditions are all-or-none (degC, %, Pa). If they are given and `air_density` is not, it is
    density_fn(T, RH, P) when a function is passed, else stored as NULL. `like`: the session whose
    setup was copied (recorded in the audit log). `profile`: the model profile (name or id) its
    imports and watch mode use; None or 'default' for the default model.
    """
    from puckapp.store.profiles import resolve_profile

    day = check_date(date)
    facility, notes = check_text(facility, "facility", MAX_NAME_CHARS), check_text(notes, "notes")
    t, rh, p = check_conditions(temperature_c, humidity_pct, pressure_pa)
    rho = check_density(air_density)
    if rho is None and t is not None and density_fn is not None:
        rho = check_density(density_fn(t, rh, p))  # type: ignore[arg-type]
    marker = None if reference_marker is None or not reference_marker.strip() else (
        check_name(reference_marker, "reference marker"))
    specs = [check_target_spec(s) for s in targets]
    names = [s.name.casefold() for s in specs]
    dupes = sorted({s.name for s in specs if names.count(s.name.casefold()) > 1})
    if dupes:
        raise PuckappError("target names must be unique in a session; repeated: " + ", ".join(dupes))
    with store.transaction() as conn:
        model = resolve_profile(store, profile)
        sid = next_id(conn, "sessions")
        conn.execute(
            "INSERT INTO sessions (id, date, facility, temperature_c, humidity_pct, pressure_pa, air_density,"
            " reference_marker, notes, created_at, profile_id) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (sid, day, facility, t, rh, p, rho, marker, notes, utc_now(), model.id if model else None))
        for spec in specs:
            _insert_target(store, sid, spec)
        created = get_session(store, sid)
        audit.record(conn, "session.new", "session", [sid],
                     f"created session {sid} on {day}" + (f" like session {like}" if like is not None else "")
                     + " with targets " + ", ".join(t.name for t in created.targets)
                     + (f", model profile {model.name}" if model else ""),
                     {"after": created.to_dict(), "like": like})
    return created


def add_target(store: Store, session_id: int, spec: TargetSpec) -> Target:
    """Add one more target to an existing session (names unique per session, ignoring case)."""
    with store.transaction() as conn:
        session = get_session(store, session_id)
        _insert_target(store, session.id, spec)
        audit.record(conn, "session.edit", "session", [session.id],
                     f"edited session {session.id}: target {spec.name.strip()} added", {"added": spec.name})
    return get_target(store, session.id, spec.name)


def delete_session(store: Store, session_id: int, *, force: bool = False) -> int:
    """Delete a session and its targets; with shots refused unless force=True (then they go too).

    Returns the number of shots deleted.
    """
    from puckapp.store.shots import _delete_shot_rows, _unlink_captures

    with store.transaction() as conn:
        session = get_session(store, session_id)
        if session.n_shots and not force:
            raise PuckappError(f"session {session.id} has {session.n_shots} shot(s); "
                               "delete with force to remove them too")
        files = _delete_shot_rows(conn, "session_id = ?", (session.id,))
        conn.execute("DELETE FROM sessions WHERE id = ?", (session.id,))
        audit.record(conn, "session.delete", "session", [session.id],
                     f"deleted session {session.id} ({session.date}" + (f", {session.facility}" if session.facility
                                                                          else "") + f") and its {len(files)} shot(s)",
                     {"before": session.to_dict(), "shots_deleted": len(files)})
    _unlink_captures(store, files)
    return len(files)


def shots_per_target(store: Store, session_id: int) -> dict[int, int]:
    """How many shots each of a session's targets holds (target id -> count; targets without shots absent)."""
    return {int(r["target_id"]): int(r["n"]) for r in store.conn.execute(
        "SELECT target_id, count(*) AS n FROM shots WHERE session_id = ? GROUP BY target_id", (int(session_id),))}
