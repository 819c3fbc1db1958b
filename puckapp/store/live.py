"""Read-only access for live views (the browser display): an open that never writes, and a cheap
change check to poll.

`open_read_only` opens the database for reading only even in a writable folder (open_store with
create=False would open a writable folder read-write and migrate an older schema). `shot_revisions`
reads a few short columns of every shot of a session (no JSON), so a live view can poll it several
times a second and re-read only the shots whose revision changed.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from puckapp.errors import PuckappError
from puckapp.store.db import (
    DB_FILENAME, DEFAULT_BUSY_TIMEOUT_S, Store, _check_path, _open_read_only, _stat, open_store, resolve_data_dir,
)


def open_read_only(data_dir: str | os.PathLike[str] | None, *,
                   busy_timeout_s: float = DEFAULT_BUSY_TIMEOUT_S) -> Store:
    """The store of data_dir opened for reading only (query_only; nothing is created, migrated on disk
    or written). A missing database gives an empty in-memory store (Store.ephemeral): open again
    once one exists. PuckappError for an unreadable, corrupt or too-new database."""
    path = resolve_data_dir(data_dir) if data_dir is None else Path(data_dir).expanduser()
    db_path = path / DB_FILENAME
    _check_path(db_path)
    if _stat(db_path) is None or not os.access(db_path, os.R_OK):
        if _stat(db_path) is not None:
            raise PuckappError(f"database file {db_path} is not readable")
        return open_store(path, create=False)  # the empty, query-only stand-in (or the lost-database error)
    return _open_read_only(path, db_path, busy_timeout_s)


def database_exists(data_dir: str | os.PathLike[str]) -> bool:
    """True when the data directory holds a database file (an ephemeral store can then be re-opened)."""
    return _stat(Path(data_dir).expanduser() / DB_FILENAME) is not None


def database_identity(store: Store) -> tuple | None:
    """What tells a reader that its store's database file is another one now (inode), or, for a store
    read into memory because its schema was older, that the file has changed (size, mtime); None
    without a file. A live view re-opens when this changes."""
    try:
        st = os.stat(store.db_path)
    except OSError:
        return None
    copied = not store.ephemeral and store.conn.execute("PRAGMA database_list").fetchone()[2] == ""
    return (st.st_ino, st.st_size, st.st_mtime_ns) if copied else (st.st_ino,)


@dataclass(frozen=True)
class ShotRevision:
    """What a live view needs to notice a change to one shot without reading its JSON."""

    shot_id: int
    session_id: int
    player_id: int
    status: str
    updated_at: str
    manual_exclusion: str | None

    @property
    def key(self) -> tuple:
        return (self.session_id, self.player_id, self.status, self.updated_at, self.manual_exclusion)


def shot_revisions(store: Store, session_id: int | None = None) -> dict[int, ShotRevision]:
    """Shot id -> its revision, of one session (None: every session); a few short columns only."""
    sql = ("SELECT id, session_id, player_id, status, coalesce(updated_at, created_at), manual_exclusion "
           "FROM shots")
    params: tuple = ()
    if session_id is not None:
        sql += " WHERE session_id = ?"
        params = (int(session_id),)
    return {int(r[0]): ShotRevision(int(r[0]), int(r[1]), int(r[2]), str(r[3]), str(r[4]), r[5])
            for r in store.conn.execute(sql, params)}
