"""The two database engines behind one adapter: SQLite (embedded default) and PostgreSQL (psycopg 3).

Store modules write one SQL text with `?` placeholders and read rows as dicts (column name -> value,
never positions). The adapter translates placeholders for PostgreSQL, opens write transactions
the way each engine needs (SQLite `BEGIN IMMEDIATE`; PostgreSQL `BEGIN` plus one transaction-level
advisory lock, so writers are serialised exactly as on SQLite and "check, then insert" stays safe
across PCs), and translates driver errors into puckapp's own (StoreError and its kinds), so no
driver exception leaves `puckapp.store`.

Chosen over SQLAlchemy Core: the SQL is already portable but for a handful of dialect spots (name
comparison, JSON arrays, schema introspection), which `Connection.dialect` branches on; one thin
adapter keeps every statement readable and adds no dependency.
"""

from __future__ import annotations

import os
import re
import socket
import sqlite3
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from puckapp.errors import PuckappError, StoreDamaged, StoreError

SQLITE = "sqlite"
POSTGRESQL = "postgresql"
PG_SCHEMES = ("postgresql://", "postgres://")
ENV_STORE = "PUCKAPP_STORE"
WRITE_LOCK_KEY = 0x7075636B  # "puck": the one advisory lock every PostgreSQL write transaction takes
PASSWORD_HINT = ("put the password in ~/.pgpass (or the file PGPASSFILE names) or in a libpq service "
                 "file (service=NAME), never in the store URL")

Row = dict[str, Any]


class StoreUnavailable(StoreError):
    """The database server cannot be reached (stopped, network gone): retry later, nothing stored."""


class StoreReadOnly(StoreError):
    """A write was refused: the store is opened read-only or the database role may only read."""


class StoreIntegrityError(StoreError):
    """A constraint refused the change (a unique key or a foreign key)."""


def host_name() -> str:
    """This PC's name, for the audit log (which PC made each change)."""
    return socket.gethostname() or "unknown"


def is_url(target: object) -> bool:
    return isinstance(target, str) and target.strip().lower().startswith(PG_SCHEMES)


def check_url(url: str) -> dict[str, str]:
    """The libpq URI's parts; PuckappError (never echoing the URL) for a password or a bad URI."""
    from psycopg.conninfo import conninfo_to_dict

    try:
        parts = {k: str(v) for k, v in conninfo_to_dict(url.strip()).items() if v is not None}
    except Exception:  # noqa: BLE001 - the driver's message may quote the URI, password and all
        raise PuckappError("--store: not a valid PostgreSQL URI (postgresql://USER@HOST:PORT/DB?sslmode=...)") \
            from None
    if "password" in parts:
        raise PuckappError(f"--store: a password in the store URL is refused; {PASSWORD_HINT}")
    return parts


def display_url(url: str) -> str:
    """The URI as it may be shown: user, host, port, database (no options, never a password)."""
    try:
        p = check_url(url)
    except PuckappError:
        return "postgresql://…"
    host = p.get("host", "")
    port = f":{p['port']}" if p.get("port") else ""
    user = f"{p['user']}@" if p.get("user") else ""
    svc = f"?service={p['service']}" if p.get("service") else ""
    return f"postgresql://{user}{host}{port}/{p.get('dbname', '')}{svc}"


_PLACEHOLDER = re.compile(r"'(?:[^']|'')*'|\"[^\"]*\"|(\?)|(%)")


def to_pyformat(sql: str) -> str:
    """`?` placeholders to psycopg's `%s` (and a literal % to %%), leaving quoted text alone."""
    def sub(m: re.Match[str]) -> str:
        if m.group(1):
            return "%s"
        if m.group(2):
            return "%%"
        return m.group(0)

    return _PLACEHOLDER.sub(sub, sql)


def _dict_factory(cursor: sqlite3.Cursor, row: tuple) -> Row:
    return {d[0]: v for d, v in zip(cursor.description, row)}


class Cursor:
    """The rows of one statement, as dicts."""

    def __init__(self, rows: list[Row], rowcount: int) -> None:
        self._rows = rows
        self.rowcount = rowcount

    def fetchone(self) -> Row | None:
        return self._rows.pop(0) if self._rows else None

    def fetchall(self) -> list[Row]:
        rows, self._rows = self._rows, []
        return rows

    def scalar(self) -> Any:
        """The first column of the first row (None when there is no row)."""
        row = self.fetchone()
        return None if row is None else next(iter(row.values()))

    def __iter__(self) -> Iterator[Row]:
        return iter(self.fetchall())


class Connection:
    """One connection to either engine: execute() with `?` placeholders, rows as dicts."""

    dialect: str = SQLITE
    where: str = "database"

    def execute(self, sql: str, params: Sequence[Any] | Mapping[str, Any] = ()) -> Cursor:
        raise NotImplementedError

    def executemany(self, sql: str, seq: Sequence[Sequence[Any]]) -> None:
        for params in seq:
            self.execute(sql, params)

    def begin(self) -> None:
        raise NotImplementedError

    def commit(self) -> None:
        raise NotImplementedError

    def rollback(self) -> None:
        raise NotImplementedError

    @property
    def in_transaction(self) -> bool:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def ping(self) -> None:
        """StoreUnavailable unless the database answers now."""
        self.execute("SELECT 1").fetchone()


def translate_sqlite(exc: sqlite3.Error, where: str, data_dir: str | None = None) -> StoreError:
    """puckapp's error for an SQLite exception: a refused constraint or a read-only store here, the
    rest as store.errors.translate words them (damage points to `puckapp doctor`)."""
    text = str(exc)
    if isinstance(exc, sqlite3.IntegrityError):
        return StoreIntegrityError(f"{where}: {text}")
    if isinstance(exc, sqlite3.OperationalError) and ("readonly" in text or "read-only" in text):
        return StoreReadOnly(f"{where} is read-only: {text}")
    from puckapp.store.errors import translate

    err = translate(exc, data_dir or where)
    return err if err is not None else StoreError(f"{where} failed: {text}")


class SqliteConnection(Connection):
    """An sqlite3 connection (autocommit mode) behind the adapter."""

    dialect = SQLITE

    def __init__(self, raw: sqlite3.Connection, where: str = "database", data_dir: str | None = None) -> None:
        self.raw = raw
        self.where = where
        self.data_dir = data_dir

    def execute(self, sql: str, params: Sequence[Any] | Mapping[str, Any] = ()) -> Cursor:
        try:
            cur = self.raw.execute(sql, params)
            cur.row_factory = _dict_factory  # type: ignore[assignment]
            rows = cur.fetchall() if cur.description else []
            return Cursor(rows, cur.rowcount)
        except sqlite3.Error as exc:
            raise translate_sqlite(exc, self.where, self.data_dir) from None

    def begin(self) -> None:
        self.execute("BEGIN IMMEDIATE")

    def commit(self) -> None:
        try:
            self.raw.commit()
        except sqlite3.Error as exc:
            raise translate_sqlite(exc, self.where, self.data_dir) from None

    def rollback(self) -> None:
        try:
            self.raw.rollback()
        except sqlite3.Error:
            pass

    @property
    def in_transaction(self) -> bool:
        return self.raw.in_transaction

    def close(self) -> None:
        self.raw.close()


def translate_pg(exc: Exception, where: str) -> StoreError:
    """puckapp's error for a psycopg exception (its text never holds a password: none is in the URI)."""
    import psycopg
    from psycopg import errors as pge

    first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    if isinstance(exc, (pge.InsufficientPrivilege, pge.ReadOnlySqlTransaction)):
        return StoreReadOnly(f"{where} refused the change: this database role may only read ({first})")
    if isinstance(exc, psycopg.IntegrityError):
        return StoreIntegrityError(f"{where}: {first}")
    if isinstance(exc, (psycopg.OperationalError, psycopg.InterfaceError)) and not isinstance(
            exc, (pge.QueryCanceled, pge.LockNotAvailable, pge.DeadlockDetected)):
        return StoreUnavailable(f"{where} is unreachable ({first})")
    return StoreError(f"{where} failed: {first}")


class PgConnection(Connection):
    """A psycopg 3 connection (autocommit; explicit BEGIN) behind the adapter; reconnects when idle."""

    dialect = POSTGRESQL

    def __init__(self, url: str, *, connect_timeout_s: int = 5) -> None:
        check_url(url)
        self.url = url.strip()
        self.where = f"database {display_url(self.url)}"
        self.connect_timeout_s = connect_timeout_s
        self.raw: Any = None
        self._connect()

    def _connect(self) -> None:
        import psycopg
        from psycopg.rows import dict_row

        try:
            self.raw = psycopg.connect(self.url, autocommit=True, row_factory=dict_row,
                                       connect_timeout=self.connect_timeout_s,
                                       application_name=f"puckapp@{host_name()}"[:63])
        except Exception as exc:  # noqa: BLE001
            self.raw = None
            raise translate_pg(exc, self.where) from None

    def _live(self) -> Any:
        if self.raw is None or self.raw.closed or self.raw.broken:
            if self.raw is not None:
                try:
                    self.raw.close()
                except Exception:  # noqa: BLE001
                    pass
                self.raw = None
            self._connect()
        return self.raw

    def execute(self, sql: str, params: Sequence[Any] | Mapping[str, Any] = ()) -> Cursor:
        import psycopg

        raw = self._live()
        try:
            cur = raw.execute(to_pyformat(sql), tuple(params) if not isinstance(params, Mapping) else params)
            rows = cur.fetchall() if cur.description else []
            return Cursor(rows, cur.rowcount)
        except psycopg.Error as exc:
            raise translate_pg(exc, self.where) from None

    def execute_raw(self, sql: str, params: Sequence[Any] = ()) -> Cursor:
        """A statement with psycopg's own `%s` placeholders (bytes parameters, DDL with literals)."""
        import psycopg

        raw = self._live()
        try:
            cur = raw.execute(sql, tuple(params))
            rows = cur.fetchall() if cur.description else []
            return Cursor(rows, cur.rowcount)
        except psycopg.Error as exc:
            raise translate_pg(exc, self.where) from None

    def begin(self) -> None:
        self.execute("BEGIN")
        try:
            self.execute("SELECT pg_advisory_xact_lock(?)", (WRITE_LOCK_KEY,))
        except BaseException:
            self.rollback()
            raise

    def commit(self) -> None:
        import psycopg

        try:
            self._live().execute("COMMIT")
        except psycopg.Error as exc:
            raise translate_pg(exc, self.where) from None

    def rollback(self) -> None:
        try:
            if self.raw is not None and not self.raw.closed and not self.raw.broken:
                self.raw.execute("ROLLBACK")
        except Exception:  # noqa: BLE001 - a lost connection has rolled back already
            pass

    @property
    def in_transaction(self) -> bool:
        from psycopg import pq

        if self.raw is None or self.raw.closed or self.raw.broken:
            return False
        return self.raw.info.transaction_status in (pq.TransactionStatus.INTRANS, pq.TransactionStatus.INERROR)

    @property
    def user(self) -> str:
        return str(self.execute("SELECT current_user AS u").scalar())

    def close(self) -> None:
        if self.raw is not None:
            try:
                self.raw.close()
            except Exception:  # noqa: BLE001
                pass


def store_target(cli_store: str | None, cli_data: str | None = None) -> str | None:
    """The PostgreSQL URL a command names, or None for an SQLite data directory.

    Precedence: --store URL, then --data DIR (SQLite), then $PUCKAPP_STORE, then $PUCKAPP_DATA.
    """
    if cli_store is not None and str(cli_store).strip():
        text = str(cli_store).strip()
        if not is_url(text):
            raise PuckappError("--store: not a PostgreSQL URI; use postgresql://USER@HOST:PORT/DB "
                               "(or --data DIR for an SQLite store)")
        check_url(text)
        return text
    if cli_data is not None and str(cli_data).strip():
        return None
    env = os.environ.get(ENV_STORE, "").strip()
    if env:
        if not is_url(env):
            raise PuckappError(f"${ENV_STORE}: not a PostgreSQL URI; use postgresql://USER@HOST:PORT/DB")
        check_url(env)
        return env
    return None
