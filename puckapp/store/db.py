"""Where the data lives and how to open it: data-directory resolution, connection setup, migrations.

One SQLite file `puckapp.sqlite3` per data directory, in WAL mode with foreign keys on and a busy
timeout, so two processes writing at once wait for each other instead of failing. Write
transactions are `BEGIN IMMEDIATE` (take the write lock up front: no lock-upgrade deadlocks).

Opening refuses to work on damage: `PRAGMA quick_check` and the schema are checked at every open,
and a damaged database is refused for writing (read-only commands get a warning) with a pointer to
`puckapp doctor`. A missing or zero-length database beside a `captures/` folder that holds files is
an error, not a fresh store (the shots would silently vanish from view). Read-only commands open
the database read-only, so they work on a read-only data directory too.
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
from puckapp.store.engine import (
    POSTGRESQL,
    Connection,
    PgConnection,
    SqliteConnection,
    StoreError,
    display_url,
    is_url,
)
from puckapp.store.schema import LATEST_VERSION, MIGRATIONS

DB_FILENAME = "puckapp.sqlite3"
CAPTURES_DIRNAME = "captures"
ENV_DATA = "PUCKAPP_DATA"
DEFAULT_BUSY_TIMEOUT_S = 30.0
SQLITE_MAX_DB_PATH = 503  # SQLite's unix VFS opens paths < 512 bytes, and adds "-journal" to this one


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
    """json.dumps default: stored records, numpy scalars/arrays, dataclasses, paths, sets and tuples."""
    from puckapp.store.records import is_record

    if is_record(obj):
        return obj.to_json()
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
    """An open puckapp store: its connection (either engine, rows as dicts) plus a local data directory.

    SQLite: the data directory holds the database and the capture copies. PostgreSQL: the database
    holds everything (captures too); the local directory only caches capture files for reading.
    Use as a context manager or call close(). The connection is in autocommit mode; group writes
    with `transaction()`. One Store must not be used from two threads at the same time.
    """

    def __init__(self, conn: Connection | sqlite3.Connection, data_dir: Path, *, ephemeral: bool = False,
                 read_only: bool = False, problems: tuple[str, ...] = (), url: str | None = None) -> None:
        if isinstance(conn, sqlite3.Connection):
            conn = SqliteConnection(conn, f"database {data_dir / DB_FILENAME}", str(data_dir))
        self.conn: Connection = conn
        self.data_dir = data_dir
        self.url = url  # the PostgreSQL URI (no password), None for SQLite
        self.ephemeral = ephemeral  # True: read-only empty stand-in for a data dir that does not exist
        self.read_only = read_only or ephemeral  # True: opened for reading only (nothing can be written)
        self.problems = problems  # what quick_check found at open (read-only opens of a damaged store)

    @property
    def engine(self) -> str:
        """'sqlite' or 'postgresql'."""
        return self.conn.dialect

    @property
    def is_pg(self) -> bool:
        return self.conn.dialect == POSTGRESQL

    @property
    def target(self) -> str:
        """What open_store needs to open this store again (a data directory or the URI)."""
        return self.url if self.url else str(self.data_dir)

    @property
    def where(self) -> str:
        """The store as named in messages (the database file, or the URI without secrets)."""
        return self.conn.where

    @property
    def db_path(self) -> Path:
        return self.data_dir / DB_FILENAME

    @property
    def captures_dir(self) -> Path:
        return self.data_dir / CAPTURES_DIRNAME

    @contextmanager
    def transaction(self) -> Iterator[Connection]:
        """A write transaction (SQLite BEGIN IMMEDIATE, PostgreSQL BEGIN + the write lock); commits on
        success, rolls back on any exception. Nested use joins the outer transaction.
        """
        if self.conn.in_transaction:
            yield self.conn
            return
        self.conn.begin()
        try:
            yield self.conn
        except BaseException:
            self.conn.rollback()
            raise
        else:
            self.conn.commit()

    def schema_version(self) -> int:
        if self.is_pg:
            from puckapp.store.schema_pg import pg_version

            return pg_version(self.conn)  # type: ignore[arg-type]
        return int(self.conn.execute("PRAGMA user_version").scalar())

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def next_id(conn: Connection, table: str) -> int:
    """A fresh id for a new row of `table` ('shots' or 'sessions'), never one used before (inside
    the caller's write transaction, which holds the store's write lock on either engine)."""
    row = conn.execute("SELECT value FROM id_high_water WHERE name = ?", (table,)).fetchone()
    top = conn.execute(f"SELECT coalesce(max(id), 0) AS top FROM {table}").scalar()
    new = max(int(row["value"]) if row else 0, int(top)) + 1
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
            data_dir.mkdir(parents=create_parents, exist_ok=True, mode=PRIVATE_DIR_MODE)
            os.chmod(data_dir, PRIVATE_DIR_MODE)  # players' data: the owner's only, whatever the umask
        except OSError as exc:
            if isinstance(exc, PermissionError) or exc.errno == errno.EROFS:
                raise PuckappError(f"cannot create data directory {data_dir}: "
                                   f"{parent} is not writable") from None
            raise PuckappError(f"cannot create data directory {data_dir}: {exc.strerror or exc}") from None
    if not _is_writable_dir(data_dir):
        raise PuckappError(f"data directory {data_dir} is not writable")


PRIVATE_DIR_MODE = 0o700  # a new data directory and its captures folder (issue 22: shared PCs)
PRIVATE_FILE_MODE = 0o600  # the database, its WAL and every stored capture
SIDECAR_SUFFIX = ".assign.json"  # beside each stored capture: its assignment (store.sidecar)


def make_private_file(path: Path) -> None:
    """Create path empty with mode 0600 (whatever the umask) if it does not exist yet."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, PRIVATE_FILE_MODE)
    except FileExistsError:
        return
    try:
        os.fchmod(fd, PRIVATE_FILE_MODE)
    finally:
        os.close(fd)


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


def doctor_hint(path: Path) -> str:
    return f"run `puckapp doctor --data {path}` to check it and repair what can be repaired"


def _check_path(db_path: Path) -> None:
    """One-line errors for database paths SQLite or the system cannot open, naming the limit."""
    n = len(os.fsencode(os.path.abspath(db_path)))
    if n > SQLITE_MAX_DB_PATH:
        raise PuckappError(f"data directory {db_path.parent} is too long: the database path would be {n} bytes "
                           f"and SQLite opens at most {SQLITE_MAX_DB_PATH}; choose a shorter --data folder")


def _stat(p: Path) -> os.stat_result | None:
    try:
        return os.stat(p)
    except FileNotFoundError:
        return None
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise PuckappError(f"data directory {p.parent} is too long for this system "
                               f"(PATH_MAX {os.pathconf('/', 'PC_PATH_MAX')} bytes, 255 per name)") from None
        if exc.errno == errno.ENOTDIR:
            return None
        raise PuckappError(f"cannot read {p}: {exc.strerror or exc}") from None


def stored_capture_count(data_dir: Path) -> int:
    """How many capture copies the data directory's captures/ folder holds (0 if none or unreadable)."""
    try:
        with os.scandir(data_dir / CAPTURES_DIRNAME) as it:
            return sum(1 for e in it if not e.name.startswith(".") and not e.name.endswith(SIDECAR_SUFFIX)
                       and e.is_file())
    except OSError:
        return 0


def _refuse_lost_database(path: Path, db_path: Path, st: os.stat_result | None) -> None:
    if st is not None and st.st_size > 0:
        return
    n = stored_capture_count(path)
    if n:
        state = "is missing" if st is None else "is empty (0 bytes)"
        raise PuckappError(f"database {db_path} {state} but {path / CAPTURES_DIRNAME} holds {n} capture file(s): "
                           f"the store was damaged or moved, not new; restore {DB_FILENAME} from a backup "
                           f"({doctor_hint(path)})")


def quick_check(conn: sqlite3.Connection) -> list[str]:
    """PRAGMA quick_check's findings (empty when the database file is sound).

    A file that is not SQLite at all raises sqlite3.DatabaseError ("file is not a database").
    """
    try:
        rows = [str(r[0]) for r in conn.execute("PRAGMA quick_check(20)").fetchall()]
    except sqlite3.DatabaseError as exc:
        if "not a database" in str(exc) or "encrypted" in str(exc):
            raise
        return [str(exc)]
    return [] if rows == ["ok"] else rows


_EXPECTED: dict[str, set[str]] | None = None


def expected_schema() -> dict[str, set[str]]:
    """Table -> column names of a database at LATEST_VERSION (made once, in memory)."""
    global _EXPECTED
    if _EXPECTED is None:
        mem = sqlite3.connect(":memory:", isolation_level=None)
        migrate(mem)
        _EXPECTED = {t: {r[1] for r in mem.execute(f"PRAGMA table_info({t})")}
                     for (t,) in mem.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        mem.close()
    return _EXPECTED


def schema_problems(conn: sqlite3.Connection) -> list[str]:
    """Tables or columns a puckapp database at this version must have but this one lacks."""
    out = []
    for table, columns in expected_schema().items():
        have = {r[1] for r in conn.execute(f"PRAGMA table_info({table})")}
        if not have:
            out.append(f"table {table} is missing")
        elif columns - have:
            out.append(f"table {table} lacks column(s) {', '.join(sorted(columns - have))}")
    return out


def _damaged(db_path: Path, problems: list[str]) -> PuckappError:
    first = problems[0] if problems else "unknown damage"
    more = f" and {len(problems) - 1} more problem(s)" if len(problems) > 1 else ""
    return PuckappError(f"database {db_path} is damaged ({first}{more}); puckapp will not write to it: "
                        f"{doctor_hint(db_path.parent)}")


def _warn(message: str) -> None:
    import warnings

    from puckapp.errors import PuckappWarning

    warnings.warn(PuckappWarning(message), stacklevel=3)


class _Pending:
    """The connection being opened, so that a failed open closes it."""

    conn: sqlite3.Connection | None = None


def _close(conn: sqlite3.Connection | None) -> None:
    if conn is not None:
        conn.close()


@contextmanager
def _opening(db_path: Path, path: Path) -> Iterator[_Pending]:
    """Open a store's database: on any error close what was opened; SQLite's errors become one line
    naming the file and what doctor can do."""
    pending = _Pending()
    try:
        yield pending
    except sqlite3.DatabaseError as exc:
        _close(pending.conn)
        raise PuckappError(f"database {db_path} is corrupt or not a puckapp database ({exc}); "
                           f"{doctor_hint(path)}") from None
    except BaseException:
        _close(pending.conn)
        raise


def _check_layout(conn: sqlite3.Connection, db_path: Path, path: Path) -> None:
    """PuckappError unless the tables and columns are those of the schema this puckapp writes."""
    missing = schema_problems(conn)
    if missing:
        raise PuckappError(f"database {db_path} is not a puckapp database of a known layout ({missing[0]}); "
                           f"{doctor_hint(path)}")


def _open_read_only(path: Path, db_path: Path, busy_timeout_s: float) -> Store:
    """The database opened for reading only (read-only folder or file); migrated in memory if older."""
    uri = db_path.resolve().as_uri()
    with _opening(db_path, path) as pending:
        try:
            conn = pending.conn = _connect(f"{uri}?mode=ro", busy_timeout_s=busy_timeout_s, uri=True)
            conn.execute("SELECT count(*) FROM sqlite_master").fetchone()
        except sqlite3.OperationalError:
            # WAL needs its -shm file; in a read-only folder without one, read the file as it is.
            _close(pending.conn)
            conn = pending.conn = _connect(f"{uri}?immutable=1", busy_timeout_s=busy_timeout_s, uri=True)
            conn.execute("SELECT count(*) FROM sqlite_master").fetchone()
        problems = quick_check(conn)
        version = int(conn.execute("PRAGMA user_version").fetchone()[0])
        if version > LATEST_VERSION:
            raise PuckappError(f"database {db_path} has schema version {version}, newer than this puckapp "
                               f"understands ({LATEST_VERSION}); upgrade puckapp")
        if version < LATEST_VERSION:
            if problems:
                raise _damaged(db_path, problems)
            mem = _connect(":memory:", busy_timeout_s=busy_timeout_s)
            conn.backup(mem)
            conn.close()
            conn = pending.conn = mem
            migrate(conn, where=f"database {db_path}")
        _check_layout(conn, db_path, path)
        conn.execute("PRAGMA query_only = ON")
    if problems:
        _warn(f"database {db_path} is damaged ({problems[0]}); reading what can be read: {doctor_hint(path)}")
    return Store(conn, path, read_only=True, problems=tuple(problems))


def open_store(data_dir: str | os.PathLike[str] | None = None, *, create: bool = True,
               create_parents: bool = False,
               busy_timeout_s: float = DEFAULT_BUSY_TIMEOUT_S, check: bool = True,
               local_dir: str | os.PathLike[str] | None = None) -> Store:
    """Open (creating and migrating as needed) the database in `data_dir` (None: resolve_data_dir(None)).

    `data_dir` may also be a PostgreSQL URI (postgresql://...): see open_pg_store (`local_dir` is then
    the folder that caches capture files for reading).

    create=True (write commands): a missing data dir is made if its parent exists (or any missing
    parents if create_parents); a damaged database is refused. create=False (read-only commands):
    nothing is created or written: a missing dir or database gives an empty, query-only in-memory
    Store, a read-only folder or file is opened read-only, a damaged database gives a warning.
    check=False skips the damage checks (puckapp doctor opens damaged stores this way).
    Raises PuckappError for an unusable directory, a corrupt / foreign / too-new database file, or a
    missing or empty database beside stored captures.
    """
    if is_url(data_dir):
        return open_pg_store(str(data_dir), create=create, local_dir=local_dir)
    path = resolve_data_dir(data_dir) if data_dir is None else Path(data_dir).expanduser()
    db_path = path / DB_FILENAME
    _check_path(db_path)
    st = _stat(db_path)
    if check:
        _refuse_lost_database(path, db_path, st)
    if not create and st is None:
        if path.exists() and not path.is_dir():
            raise PuckappError(f"data directory {path} is not a directory")
        conn = _connect(":memory:", busy_timeout_s=busy_timeout_s)
        migrate(conn)
        conn.execute("PRAGMA query_only = ON")
        return Store(conn, path, ephemeral=True)
    if not create and (not _is_writable_dir(path) or not os.access(db_path, os.R_OK | os.W_OK)):
        if not os.access(db_path, os.R_OK):
            raise PuckappError(f"database file {db_path} is not readable")
        return _open_read_only(path, db_path, busy_timeout_s)
    _prepare_dir(path, create_parents)
    if db_path.exists() and not os.access(db_path, os.R_OK | os.W_OK):
        raise PuckappError(f"database file {db_path} is not readable and writable")
    problems: list[str] = []
    if st is None:  # a new database: created 0600 before SQLite opens it (its WAL and SHM copy the mode)
        try:
            make_private_file(db_path)
        except OSError as exc:
            raise PuckappError(f"cannot create {db_path}: {exc.strerror or exc}") from None
    with _opening(db_path, path) as pending:
        conn = pending.conn = _connect(str(db_path), busy_timeout_s=busy_timeout_s)
        if check and st is not None and st.st_size > 0:
            problems = quick_check(conn)
            if problems and create:
                raise _damaged(db_path, problems)
        mode = conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]
        if str(mode).lower() != "wal":
            raise PuckappError(f"database {db_path} could not be switched to WAL mode (got {mode})")
        if not problems:
            migrate(conn, where=f"database {db_path}")
        if check:
            _check_layout(conn, db_path, path)
        conn.execute("SELECT count(*) FROM players").fetchone()
    if problems:
        conn.execute("PRAGMA query_only = ON")
        _warn(f"database {db_path} is damaged ({problems[0]}); reading what can be read: {doctor_hint(path)}")
        return Store(conn, path, read_only=True, problems=tuple(problems))
    return Store(conn, path)


def pg_cache_dir(url: str) -> Path:
    """The per-user folder caching a PostgreSQL store's capture files for reading (one per server/db)."""
    import hashlib

    key = hashlib.sha256(display_url(url).encode()).hexdigest()[:16]
    return Path(tempfile.gettempdir()) / f"puckapp-{os.getuid() if hasattr(os, 'getuid') else 'user'}" / key


def open_pg_store(url: str, *, create: bool = True, local_dir: str | os.PathLike[str] | None = None,
                  migrate_schema: bool = False) -> Store:
    """Open a PostgreSQL store. Its schema must be at this puckapp's version (`puckapp store init`
    creates or migrates it; migrate_schema=True does it here). create=False: opened for reading."""
    from puckapp.store.schema_pg import migrate_pg, pg_version

    conn = PgConnection(url)
    try:
        if migrate_schema:
            migrate_pg(conn, LATEST_VERSION)
        version = pg_version(conn)
        if version == 0:
            raise PuckappError(f"{conn.where} holds no puckapp store yet: run "
                               f"`puckapp store init --store {display_url(url)}`")
        if version > LATEST_VERSION:
            raise PuckappError(f"{conn.where} has schema version {version}, newer than this puckapp "
                               f"understands ({LATEST_VERSION}); upgrade puckapp")
        if version < LATEST_VERSION:
            raise PuckappError(f"{conn.where} has schema version {version}; run "
                               f"`puckapp store init --store {display_url(url)}` to migrate it to {LATEST_VERSION}")
    except BaseException:
        conn.close()
        raise
    local = Path(local_dir).expanduser() if local_dir is not None else pg_cache_dir(url)
    return Store(conn, local, read_only=not create, url=url.strip())


def store_health(store: Store) -> str | None:
    """None if the store answers now, else why not (a PostgreSQL server stopped or unreachable)."""
    try:
        store.conn.ping()
    except PuckappError as exc:
        return str(exc)
    return None
