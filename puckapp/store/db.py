"""Where the data lives and how to open it: data-directory resolution, connection setup, migrations.

One SQLite file `puckapp.sqlite3` per data directory, in WAL mode with foreign keys on and a busy
timeout, so two processes writing at once wait for each other instead of failing. Write
transactions are `BEGIN IMMEDIATE` (take the write lock up front: no lock-upgrade deadlocks).
"""

from __future__ import annotations

import dataclasses
import errno
import json
import math
import os
import sqlite3
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store.schema import LATEST_VERSION, MIGRATIONS

DB_FILENAME = "puckapp.sqlite3"
CAPTURES_DIRNAME = "captures"
ENV_DATA = "PUCKAPP_DATA"
DEFAULT_BUSY_TIMEOUT_S = 30.0


def default_data_dir() -> Path:
    """The platform's per-user data directory for puckapp (e.g. ~/.local/share/puckapp)."""
    import platformdirs

    return Path(platformdirs.user_data_dir("puckapp", appauthor=False))


def resolve_data_dir(cli_value: str | os.PathLike[str] | None) -> Path:
    """The data directory: `--data` value if given, else $PUCKAPP_DATA if set and non-empty, else the platform dir."""
    if cli_value is not None and str(cli_value).strip():
        return Path(cli_value).expanduser()
    env = os.environ.get(ENV_DATA, "").strip()
    if env:
        return Path(env).expanduser()
    return default_data_dir()


def utc_now() -> str:
    """Current UTC time as ISO 8601 with seconds ('2024-01-31T12:00:00+00:00')."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _jsonable(obj: Any) -> Any:
    """json.dumps default: numpy scalars/arrays, dataclasses, paths, sets and tuples."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return obj.tolist()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def _nan_to_none(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {str(k): _nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_nan_to_none(v) for v in obj]
    return obj


def to_json(value: Any, what: str = "value") -> str:
    """Strict JSON text for a stored field; NaN/inf become null so the text is portable."""
    try:
        plain = json.loads(json.dumps(value, default=_jsonable))
        return json.dumps(_nan_to_none(plain), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise PuckappError(f"cannot store {what} as JSON: {exc}") from None


def from_json(text: str | None, default: Any = None) -> Any:
    return default if text is None else json.loads(text)


class Store:
    """An open puckapp database plus its data directory (where captures are copied).

    Use as a context manager or call close(). The connection is in autocommit mode; group writes
    with `transaction()`. One Store must not be used from two threads at the same time.
    """

    def __init__(self, conn: sqlite3.Connection, data_dir: Path, *, ephemeral: bool = False) -> None:
        self.conn = conn
        self.data_dir = data_dir
        self.ephemeral = ephemeral  # True: read-only empty stand-in for a data dir that does not exist

    @property
    def db_path(self) -> Path:
        return self.data_dir / DB_FILENAME

    @property
    def captures_dir(self) -> Path:
        return self.data_dir / CAPTURES_DIRNAME

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """A write transaction (BEGIN IMMEDIATE); commits on success, rolls back on any exception.

        Nested use joins the outer transaction.
        """
        if self.conn.in_transaction:
            yield self.conn
            return
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            yield self.conn
        except BaseException:
            self.conn.rollback()
            raise
        else:
            self.conn.commit()

    def schema_version(self) -> int:
        return int(self.conn.execute("PRAGMA user_version").fetchone()[0])

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def next_id(conn: sqlite3.Connection, table: str) -> int:
    """A fresh id for a new row of `table` ('shots' or 'sessions'), never one used before (inside
    the caller's write transaction)."""
    row = conn.execute("SELECT value FROM id_high_water WHERE name = ?", (table,)).fetchone()
    top = conn.execute(f"SELECT coalesce(max(id), 0) FROM {table}").fetchone()[0]
    new = max(int(row[0]) if row else 0, int(top)) + 1
    conn.execute("INSERT INTO id_high_water (name, value) VALUES (?, ?) ON CONFLICT(name) DO UPDATE "
                 "SET value = excluded.value", (table, new))
    return new


def _is_writable_dir(path: Path) -> bool:
    """True if a file can actually be created in `path` (catches read-only mounts and ACLs too)."""
    try:
        with tempfile.NamedTemporaryFile(dir=path, prefix=".puckapp-probe-"):
            return True
    except OSError:
        return False


def _prepare_dir(data_dir: Path, create_parents: bool) -> None:
    if data_dir.exists() and not data_dir.is_dir():
        raise PuckappError(f"data directory {data_dir} is not a directory")
    if not data_dir.exists():
        parent = data_dir.parent
        if not create_parents and not parent.is_dir():
            state = "is not a directory" if parent.exists() else "does not exist"
            raise PuckappError(f"data directory {data_dir} does not exist and its parent {parent} {state}")
        try:
            data_dir.mkdir(parents=create_parents, exist_ok=True)
        except OSError as exc:
            if isinstance(exc, PermissionError) or exc.errno == errno.EROFS:
                raise PuckappError(f"cannot create data directory {data_dir}: "
                                   f"{parent} is not writable") from None
            raise PuckappError(f"cannot create data directory {data_dir}: {exc.strerror or exc}") from None
    if not _is_writable_dir(data_dir):
        raise PuckappError(f"data directory {data_dir} is not writable")


def _connect(target: str, *, busy_timeout_s: float, uri: bool = False) -> sqlite3.Connection:
    conn = sqlite3.connect(target, timeout=busy_timeout_s, isolation_level=None,
                           check_same_thread=False, uri=uri)
    conn.execute(f"PRAGMA busy_timeout = {int(busy_timeout_s * 1000)}")
    conn.execute("PRAGMA foreign_keys = ON")
    return conn


def migrate(conn: sqlite3.Connection, where: str = "database") -> int:
    """Bring the schema to LATEST_VERSION in one transaction; returns the version found before."""
    version = int(conn.execute("PRAGMA user_version").fetchone()[0])
    if version > LATEST_VERSION:
        raise PuckappError(f"{where} has schema version {version}, newer than this puckapp "
                           f"understands ({LATEST_VERSION}); upgrade puckapp")
    if version == LATEST_VERSION:
        return version
    conn.execute("BEGIN IMMEDIATE")
    try:
        # Re-read under the write lock: another process may have migrated meanwhile.
        found = version = int(conn.execute("PRAGMA user_version").fetchone()[0])
        if version == 0:
            n_tables = conn.execute("SELECT count(*) FROM sqlite_master WHERE type = 'table'").fetchone()[0]
            if n_tables:
                raise PuckappError(f"{where} is an SQLite file but not a puckapp database")
        for step in MIGRATIONS[version:]:
            step(conn)
        conn.execute(f"PRAGMA user_version = {LATEST_VERSION}")
    except BaseException:
        conn.rollback()
        raise
    conn.commit()
    return found


def open_store(data_dir: str | os.PathLike[str] | None = None, *, create: bool = True,
               create_parents: bool = False,
               busy_timeout_s: float = DEFAULT_BUSY_TIMEOUT_S) -> Store:
    """Open (creating and migrating as needed) the database in `data_dir` (None: resolve_data_dir(None)).

    create=True (write commands): a missing data dir is made if its parent exists (or any missing
    parents if create_parents). create=False (read-only commands): if the dir or database does not
    exist, return an empty, query-only in-memory Store instead of creating files.
    Raises PuckappError for an unusable directory or a corrupt / foreign / too-new database file.
    """
    path = resolve_data_dir(data_dir) if data_dir is None else Path(data_dir).expanduser()
    db_path = path / DB_FILENAME
    if not create and not db_path.exists():
        if path.exists() and not path.is_dir():
            raise PuckappError(f"data directory {path} is not a directory")
        conn = _connect(":memory:", busy_timeout_s=busy_timeout_s)
        migrate(conn)
        conn.execute("PRAGMA query_only = ON")
        return Store(conn, path, ephemeral=True)
    _prepare_dir(path, create_parents)
    if db_path.exists() and not os.access(db_path, os.R_OK | os.W_OK):
        raise PuckappError(f"database file {db_path} is not readable and writable")
    conn = None
    try:
        conn = _connect(str(db_path), busy_timeout_s=busy_timeout_s)
        mode = conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]
        if str(mode).lower() != "wal":
            raise PuckappError(f"database {db_path} could not be switched to WAL mode (got {mode})")
        migrate(conn, where=f"database {db_path}")
        conn.execute("SELECT count(*) FROM players").fetchone()
    except sqlite3.DatabaseError as exc:
        if conn is not None:
            conn.close()
        raise PuckappError(f"database {db_path} is corrupt or not a puckapp database ({exc})") from None
    except BaseException:
        if conn is not None:
            conn.close()
        raise
    return Store(conn, path)
