"""Store administration on either engine: init (create or migrate, roles), status, and copy of an
SQLite data directory into an empty PostgreSQL store (every row, every capture, verified)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store.db import DB_FILENAME, Store, open_pg_store, open_store, stored_capture_count
from puckapp.store.engine import PgConnection, StoreError, display_url
from puckapp.store.schema import LATEST_VERSION

STAFF_ROLE = "puckapp_staff"
READER_ROLE = "puckapp_reader"

# Copied in this order (foreign keys), every column of each, ids kept.
COPY_TABLES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("players", ("id", "name", "hand", "notes", "created_at", "name_key")),
    ("profiles", ("id", "name", "parameters_json", "fit_json", "sessions_json", "n_shots", "notes", "created_at")),
    ("sessions", ("id", "date", "facility", "temperature_c", "humidity_pct", "pressure_pa", "air_density",
                  "reference_marker", "notes", "created_at", "profile_id")),
    ("targets", ("id", "session_id", "name", "dx", "dy", "dz", "diameter_m", "height_m")),
    ("import_batches", ("id", "source", "started_at", "undone_at")),
    ("shots", ("id", "player_id", "session_id", "target_id", "shot_type", "capture_sha256", "capture_file",
               "original_name", "format", "launch_json", "prediction_json", "measured_json", "status",
               "exclusions_json", "model_options_json", "created_at", "extra_json", "updated_at", "batch_id",
               "manual_exclusion", "manual_excluded_at")),
    ("audit_log", ("id", "at", "action", "entity", "entity_ids_json", "summary", "details_json", "host")),
    ("settings", ("key", "value_json", "updated_at")),
    ("id_high_water", ("name", "value")),
)
COUNTED = ("players", "profiles", "sessions", "targets", "import_batches", "shots", "audit_log", "settings")


def init_store(url: str, *, roles: bool = False) -> dict[str, Any]:
    """Create or migrate the PostgreSQL store at `url` (and, with roles, the staff and reader roles)."""
    store = open_pg_store(url, migrate_schema=True)
    try:
        if roles:
            create_roles(store.conn)  # type: ignore[arg-type]
        return {**status(store), "roles": [STAFF_ROLE, READER_ROLE] if roles else []}
    finally:
        store.close()


def create_roles(conn: PgConnection) -> None:
    """puckapp_staff (read and write) and puckapp_reader (read only), both LOGIN without a password
    (set one with ALTER ROLE ... PASSWORD and put it in each PC's ~/.pgpass)."""
    conn.begin()
    try:
        for role in (STAFF_ROLE, READER_ROLE):
            if not conn.execute("SELECT 1 AS x FROM pg_roles WHERE rolname = ?", (role,)).fetchone():
                conn.execute_raw(f"CREATE ROLE {role} LOGIN")
        db = conn.execute("SELECT current_database() AS d").scalar()
        schema = conn.execute("SELECT current_schema() AS s").scalar()
        q = '"' + str(db).replace('"', '""') + '"'
        conn.execute_raw(f"GRANT CONNECT ON DATABASE {q} TO {STAFF_ROLE}, {READER_ROLE}")
        conn.execute_raw(f"GRANT USAGE ON SCHEMA {schema} TO {STAFF_ROLE}, {READER_ROLE}")
        conn.execute_raw(f"GRANT SELECT, INSERT, UPDATE, DELETE ON ALL TABLES IN SCHEMA {schema} TO {STAFF_ROLE}")
        conn.execute_raw(f"REVOKE INSERT, UPDATE, DELETE ON puckapp_schema FROM {STAFF_ROLE}")
        conn.execute_raw(f"GRANT USAGE, SELECT, UPDATE ON ALL SEQUENCES IN SCHEMA {schema} TO {STAFF_ROLE}")
        conn.execute_raw(f"GRANT SELECT ON ALL TABLES IN SCHEMA {schema} TO {READER_ROLE}")
        conn.execute_raw(f"REVOKE INSERT, UPDATE, DELETE, TRUNCATE ON ALL TABLES IN SCHEMA {schema} "
                         f"FROM {READER_ROLE}")
    except BaseException:
        conn.rollback()
        raise
    conn.commit()


def _count(store: Store, table: str) -> int:
    return int(store.conn.execute(f"SELECT count(*) AS n FROM {table}").scalar())


def capture_count(store: Store) -> int:
    """Stored capture files: rows of `captures` (PostgreSQL) or files in captures/ (SQLite)."""
    if store.is_pg:
        return _count(store, "captures")
    return stored_capture_count(store.data_dir)


def status(store: Store) -> dict[str, Any]:
    """The status JSON: engine, schema_version and the counts (contract keys), plus where."""
    return {"engine": store.engine, "schema_version": store.schema_version(),
            "players": _count(store, "players"), "sessions": _count(store, "sessions"),
            "shots": _count(store, "shots"), "captures": capture_count(store),
            "store": display_url(store.url) if store.url else str(store.data_dir)}


def _sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()


def copy_store(src_dir: str | os.PathLike[str], url: str) -> dict[str, Any]:
    """Copy the SQLite store in src_dir into the empty PostgreSQL store at url, in one transaction:
    every row (ids kept) and every capture (verified by sha256 before and after). Refuses a
    non-empty target; on any mismatch nothing is left in the target."""
    src_path = Path(src_dir).expanduser()
    if not (src_path / DB_FILENAME).is_file():
        raise PuckappError(f"--from {src_path}: no puckapp store there (no {DB_FILENAME})")
    src = open_store(src_path, create=False)
    try:
        dst = open_pg_store(url, migrate_schema=True)
    except BaseException:
        src.close()
        raise
    try:
        busy = {t: _count(dst, t) for t in (*COUNTED, "captures")}
        if any(busy.values()):
            held = ", ".join(f"{n} {t}" for t, n in busy.items() if n)
            raise PuckappError(f"--to {display_url(url)}: the target store is not empty ({held}); "
                               f"copy only into a new store")
        counts = {t: _count(src, t) for t in COUNTED}
        shots = src.conn.execute("SELECT capture_sha256, capture_file FROM shots ORDER BY id").fetchall()
        conn: PgConnection = dst.conn  # type: ignore[assignment]
        with dst.transaction():
            conn.execute("DELETE FROM id_high_water")
            for sha_row in shots:
                path = src.data_dir / sha_row["capture_file"]
                try:
                    data = path.read_bytes()
                except OSError as exc:
                    raise PuckappError(f"--from {src_path}: capture {path.name} cannot be read "
                                       f"({exc.strerror or exc}); nothing copied") from None
                if hashlib.sha256(data).hexdigest() != sha_row["capture_sha256"]:
                    raise PuckappError(f"--from {src_path}: capture {path.name} does not match its stored "
                                       f"sha256 (run `puckapp doctor --data {src_path}`); nothing copied")
                conn.execute("INSERT INTO captures (sha256, data, size, created_at) VALUES (?, ?, ?, ?)",
                             (sha_row["capture_sha256"], data, len(data), "copied"))
            for table, columns in COPY_TABLES:
                have = {r["name"] for r in src.conn.execute(f"PRAGMA table_info({table})")}
                cols = [c for c in columns if c in have]
                rows = src.conn.execute(f"SELECT {', '.join(cols)} FROM {table}").fetchall()
                sql = f"INSERT INTO {table} ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})"
                raw = conn._live()  # one prepared statement for all rows of the table
                try:
                    with raw.cursor() as cur:
                        cur.executemany(sql.replace("?", "%s"), [tuple(r[c] for c in cols) for r in rows])
                except Exception as exc:  # noqa: BLE001 - the driver's error, in puckapp's words
                    from puckapp.store.engine import translate_pg

                    raise translate_pg(exc, conn.where) from None
            from puckapp.store.schema_pg import IDENTITY_TABLES

            for table in IDENTITY_TABLES:
                conn.execute(f"SELECT setval(pg_get_serial_sequence('{table}', 'id'), "
                             f"coalesce((SELECT max(id) FROM {table}), 0) + 1, false)")
            got = {t: _count(dst, t) for t in COUNTED}
            if got != counts:
                diff = ", ".join(f"{t} {counts[t]} -> {got[t]}" for t in COUNTED if got[t] != counts[t])
                raise PuckappError(f"copy verification failed ({diff}); nothing copied")
            bad = conn.execute("SELECT count(*) AS n FROM captures c WHERE encode(sha256(c.data), 'hex') "
                               "<> c.sha256 OR NOT EXISTS (SELECT 1 FROM shots s WHERE "
                               "s.capture_sha256 = c.sha256)").scalar()
            if bad or _count(dst, "captures") != len(shots):
                raise PuckappError(f"copy verification failed: {bad} capture(s) differ from their sha256; "
                                   f"nothing copied")
        return {"from": str(src_path), "to": display_url(url), **counts, "captures": len(shots),
                "verified": True}
    except StoreError as exc:
        raise PuckappError(f"store copy: {exc}; nothing copied") from None
    finally:
        src.close()
        dst.close()


def assert_latest(store: Store) -> None:
    if store.schema_version() != LATEST_VERSION:
        raise PuckappError(f"{store.where} is at schema version {store.schema_version()}, not {LATEST_VERSION}")
