"""`puckapp doctor` on a PostgreSQL store: the schema, foreign keys, the JSON of every row, and the
sha256 of every stored capture (the server itself guards the pages; there is no file to salvage)."""

from __future__ import annotations

from pathlib import Path

from puckapp.store.db import open_pg_store
from puckapp.store.doctor import _JSON, _OTHER_JSON, DoctorReport, Finding, _decode_problem
from puckapp.store.engine import display_url

# (what, query counting rows whose reference is missing)
_FOREIGN_KEYS = (
    ("shots without their player", "SELECT count(*) AS n FROM shots s WHERE NOT EXISTS "
                                   "(SELECT 1 FROM players p WHERE p.id = s.player_id)"),
    ("shots without their session's target", "SELECT count(*) AS n FROM shots s WHERE NOT EXISTS "
     "(SELECT 1 FROM targets t WHERE t.id = s.target_id AND t.session_id = s.session_id)"),
    ("shots without their capture", "SELECT count(*) AS n FROM shots s WHERE NOT EXISTS "
                                    "(SELECT 1 FROM captures c WHERE c.sha256 = s.capture_sha256)"),
    ("shots of a missing import batch", "SELECT count(*) AS n FROM shots s WHERE s.batch_id IS NOT NULL AND "
     "NOT EXISTS (SELECT 1 FROM import_batches b WHERE b.id = s.batch_id)"),
    ("targets without their session", "SELECT count(*) AS n FROM targets t WHERE NOT EXISTS "
                                      "(SELECT 1 FROM sessions s WHERE s.id = t.session_id)"),
    ("sessions of a missing profile", "SELECT count(*) AS n FROM sessions s WHERE s.profile_id IS NOT NULL AND "
     "NOT EXISTS (SELECT 1 FROM profiles p WHERE p.id = s.profile_id)"),
)


def check_pg_store(url: str) -> DoctorReport:
    """Every check of a PostgreSQL store, nothing changed."""
    from puckapp.store.db import expected_schema

    store = open_pg_store(url, create=False)
    conn = store.conn
    findings: list[Finding] = []
    checks: list[str] = []
    try:
        counts = {"schema_version": store.schema_version()}
        have: dict[str, set[str]] = {}
        for r in conn.execute("SELECT table_name, column_name FROM information_schema.columns "
                              "WHERE table_schema = current_schema()"):
            have.setdefault(r["table_name"], set()).add(r["column_name"])
        for table, columns in expected_schema().items():
            if table not in have:
                findings.append(Finding("schema", f"table {table} is missing"))
            elif columns - have[table]:
                findings.append(Finding("schema", f"table {table} lacks column(s) "
                                                  f"{', '.join(sorted(columns - have[table]))}"))
        checks.append("schema")
        for table in ("players", "sessions", "shots", "captures"):
            counts[table] = int(conn.execute(f"SELECT count(*) AS n FROM {table}").scalar())
        for what, sql in _FOREIGN_KEYS:
            n = int(conn.execute(sql).scalar())
            if n:
                findings.append(Finding("foreign_key", f"{n} {what}"))
        checks.append("foreign keys")
        cols = ", ".join(c for c, _ in _JSON)
        for row in conn.execute(f"SELECT id, original_name, {cols} FROM shots ORDER BY id"):
            for column, kind in _JSON:
                problem = _decode_problem(row[column], kind)
                if problem:
                    findings.append(Finding("json", f"shot {row['id']} ({row['original_name']}): stored "
                                                    f"{column} {problem}", shot_id=row["id"]))
                    break
        checks.append("shot JSON")
        for table, key, label, columns in _OTHER_JSON:
            names = ", ".join(c for c, _, _ in columns)
            for row in conn.execute(f"SELECT {key} AS k, {label} AS l, {names} FROM {table}"):
                for column, kind, _how in columns:
                    problem = _decode_problem(row[column], kind)
                    if problem:
                        findings.append(Finding("json", f"{table} {row['k']}: stored {column} {problem}",
                                                table=table, row_id=row["k"]))
                        break
        checks.append("audit log, settings and profile JSON")
        for r in conn.execute("SELECT sha256, size, length(data) AS got, encode(sha256(data), 'hex') AS digest "
                              "FROM captures ORDER BY sha256"):
            if r["digest"] != r["sha256"] or int(r["got"]) != int(r["size"]):
                findings.append(Finding("capture_changed", f"stored capture {r['sha256'][:12]}… does not match "
                                                           f"its sha256 (or size)"))
        orphans = int(conn.execute("SELECT count(*) AS n FROM captures c WHERE NOT EXISTS "
                                   "(SELECT 1 FROM shots s WHERE s.capture_sha256 = c.sha256)").scalar())
        if orphans:
            findings.append(Finding("orphan_capture", f"{orphans} stored capture(s) belong to no shot"))
        checks.append("capture sha256")
    finally:
        store.close()
    return DoctorReport(Path(display_url(url)), counts, tuple(findings), checks=tuple(checks),
                        notes=("PostgreSQL store: --repair re-analysis is not available here; restore from "
                               "a backup or re-import",) if findings else ())
