"""The audit log: one row per change to the stored data (what changed, when), written in the same
transaction as the change itself, so the log and the data can never disagree.

Actions are dotted names: shot.import, shot.move, shot.exclude, shot.include, shot.delete,
shot.replace, import.undo, session.new, session.edit, session.model, session.delete, player.add,
player.edit, player.delete, profile.new, profile.replace, profile.delete, and doctor's repairs. `details` holds the values
before and after, as JSON.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from puckapp.store.db import Store, from_json, to_json, utc_now
from puckapp.store.engine import Connection, host_name


@dataclass(frozen=True)
class AuditEntry:
    """One recorded change: when, which action on which entity (ids), a readable line, the details."""

    id: int
    at: str
    action: str
    entity: str
    entity_ids: tuple[int, ...]
    summary: str
    details: dict[str, Any] = field(default_factory=dict, hash=False)
    host: str | None = None  # the PC that made the change (None: recorded before schema v7)

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "at": self.at, "action": self.action, "entity": self.entity,
                "entity_ids": list(self.entity_ids), "summary": self.summary, "details": self.details,
                "host": self.host}


def record(conn: Connection, action: str, entity: str, ids: Iterable[int], summary: str,
           details: Mapping[str, Any] | None = None) -> None:
    """Append an entry; must run inside the write transaction of the change it describes."""
    if not conn.in_transaction:
        raise RuntimeError("audit.record must run inside the change's transaction")
    conn.execute("INSERT INTO audit_log (at, action, entity, entity_ids_json, summary, details_json, host)"
                 " VALUES (?, ?, ?, ?, ?, ?, ?)",
                 (utc_now(), action, entity, to_json([int(i) for i in ids], "audit ids"), summary,
                  to_json(dict(details or {}), "audit details"), host_name()))


def list_audit(store: Store, *, entity: str | None = None, entity_id: int | None = None,
               limit: int | None = None) -> list[AuditEntry]:
    """Entries newest first, optionally only those about one entity kind (and one id of it)."""
    where, params = [], []
    if entity is not None:
        where.append("entity = ?")
        params.append(entity)
    by_id = entity_id is not None and store.is_pg  # PostgreSQL: filtered here (a damaged list never errors)
    if entity_id is not None and not store.is_pg:
        where.append("EXISTS (SELECT 1 FROM json_each(entity_ids_json) WHERE value = ?)")
        params.append(int(entity_id))
    elif by_id:
        where.append("entity_ids_json LIKE ?")  # a cheap pre-filter; the exact test is below
        params.append(f"%{int(entity_id)}%")
    sql = ("SELECT id, at, action, entity, entity_ids_json, summary, details_json, host FROM audit_log"
           + (" WHERE " + " AND ".join(where) if where else "") + " ORDER BY id DESC")
    if limit is not None and not by_id:
        sql += f" LIMIT {max(int(limit), 0)}"
    out = [AuditEntry(r["id"], r["at"], r["action"], r["entity"], _ids(r["entity_ids_json"]), r["summary"],
                      _details(r["details_json"]), r["host"])
           for r in store.conn.execute(sql, params)]
    if by_id:
        out = [e for e in out if int(entity_id) in e.entity_ids]  # type: ignore[arg-type]
        if limit is not None:
            out = out[:max(int(limit), 0)]
    return out


def _ids(text: str | None) -> tuple[int, ...]:
    """The entry's ids; none if the stored list is damaged (the summary still says what changed)."""
    try:
        value = from_json(text, [])
    except (TypeError, ValueError):
        return ()
    if not isinstance(value, list):
        return ()
    return tuple(int(v) for v in value if isinstance(v, int) and not isinstance(v, bool))


def _details(text: str | None) -> dict[str, Any]:
    """The entry's details; a damaged one is kept as its raw text under "damaged", never an error."""
    try:
        value = from_json(text, {})
    except (TypeError, ValueError):
        return {"damaged": str(text)[:2000]}
    return value if isinstance(value, dict) else {"damaged": str(text)[:2000]}


def _mentions_session(value: Any, session_id: int) -> bool:
    """True if a details value names the session anywhere (a "session_id" key, before or after)."""
    if isinstance(value, dict):
        for k, v in value.items():
            if k in ("session_id", "session") and v == session_id and not isinstance(v, bool):
                return True
            if _mentions_session(v, session_id):
                return True
    elif isinstance(value, list):
        return any(_mentions_session(v, session_id) for v in value)
    return False


def list_session_audit(store: Store, session_id: int, *, limit: int | None = None) -> list[AuditEntry]:
    """Every change to a session and to its shots (imports, replacements, moves in or out,
    exclusions, inclusions, deletions, undone imports, re-analyses), newest first."""
    shot_ids = {int(r["id"]) for r in store.conn.execute("SELECT id FROM shots WHERE session_id = ?",
                                                      (int(session_id),))}
    out = []
    for e in list_audit(store):
        if e.entity == "session" and session_id in e.entity_ids:
            out.append(e)
        elif e.entity == "shot" and (shot_ids.intersection(e.entity_ids) or _mentions_session(e.details, session_id)):
            out.append(e)
        if limit is not None and len(out) >= limit:
            break
    return out
