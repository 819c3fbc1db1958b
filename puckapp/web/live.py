"""One read-only Store shared by the display's requests, and the poller that notices new and changed shots.

Any process may store a shot (the TUI's watch, `puckapp watch`, `puckapp import`), so the display
cannot be told: it looks. Every POLL_S it reads each shot's revision (store.live.shot_revisions: a
few short columns, no JSON), compares with the last look, and wakes the event streams with what
changed ("new", "changed", "deleted"). The Store is used by one thread at a time (its lock).
"""

from __future__ import annotations

import asyncio
import sys
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from puckapp.store import Store
from puckapp.store.live import ShotRevision, database_exists, database_identity, open_read_only, shot_revisions

T = TypeVar("T")
POLL_S = 0.3
KEEP_CHANGES = 1000


@dataclass(frozen=True)
class Change:
    """One noticed change: the poll revision it belongs to, the shot, its session and what happened."""

    revision: int
    shot_id: int
    session_id: int
    change: str           # "new" | "changed" | "deleted"


class Reader:
    """The display's Store (read-only) behind a lock; re-opened once a missing database appears."""

    def __init__(self, data_dir: Path) -> None:
        self.data_dir = data_dir
        self.lock = threading.Lock()
        self.store: Store = open_read_only(data_dir)
        self._file = self._identity()

    def _identity(self) -> tuple | None:
        return database_identity(self.store)

    def run(self, fn: Callable[..., T], *args: Any) -> T:
        """fn(store, *args) with the Store to itself; re-opened first when the database file appeared,
        was replaced (e.g. by doctor --repair) or, for an in-memory copy, changed."""
        with self.lock:
            if (self.store.ephemeral and database_exists(self.data_dir)) or (
                    not self.store.ephemeral and self._identity() != self._file):
                self.store.close()
                self.store = open_read_only(self.data_dir)
                self._file = self._identity()
            return fn(self.store, *args)

    def close(self) -> None:
        with self.lock:
            self.store.close()


def diff(old: dict[int, ShotRevision], new: dict[int, ShotRevision], revision: int) -> list[Change]:
    """What changed between two looks, in shot order."""
    out = []
    for sid in sorted(set(old) | set(new)):
        if sid not in old:
            out.append(Change(revision, sid, new[sid].session_id, "new"))
        elif sid not in new:
            out.append(Change(revision, sid, old[sid].session_id, "deleted"))
        elif old[sid].key != new[sid].key:
            out.append(Change(revision, sid, new[sid].session_id, "changed"))
            if old[sid].session_id != new[sid].session_id:   # moved: the old session loses it
                out.append(Change(revision, sid, old[sid].session_id, "deleted"))
    return out


class Hub:
    """Polls the store and lets event streams wait for the next change."""

    def __init__(self, reader: Reader, poll_s: float = POLL_S) -> None:
        self.reader, self.poll_s = reader, poll_s
        self.revision = 0
        self.changes: deque[Change] = deque(maxlen=KEEP_CHANGES)
        self._seen: dict[int, ShotRevision] | None = None
        self._cond: asyncio.Condition | None = None
        self._task: asyncio.Task | None = None
        self._warned = False
        self.closing = False          # set when the server stops: event streams end

    async def start(self) -> None:
        self._cond = asyncio.Condition()
        self._seen = await asyncio.to_thread(self.reader.run, shot_revisions)
        self._task = asyncio.create_task(self._loop())

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except asyncio.CancelledError:
                pass

    async def poll_once(self) -> list[Change]:
        """One look at the store; the changes since the last look (also kept and announced)."""
        new = await asyncio.to_thread(self.reader.run, shot_revisions)
        found = diff(self._seen or {}, new, self.revision + 1)
        self._seen = new
        if found:
            self.revision += 1
            self.changes.extend(found)
            assert self._cond is not None
            async with self._cond:
                self._cond.notify_all()
        return found

    async def _loop(self) -> None:
        while True:
            await asyncio.sleep(self.poll_s)
            try:
                await self.poll_once()
                self._warned = False
            except asyncio.CancelledError:
                raise
            except Exception as exc:  # a locked or damaged database: say so once, keep looking
                if not self._warned:
                    sys.stderr.write(f"puckapp display: cannot read the store: {exc}\n")
                    self._warned = True

    def since(self, revision: int) -> list[Change]:
        return [c for c in self.changes if c.revision > revision]

    async def wait(self, revision: int, timeout_s: float) -> list[Change]:
        """The changes after `revision`, waiting up to timeout_s for some (empty on timeout or when closing)."""
        assert self._cond is not None
        if self.revision > revision:
            return self.since(revision)
        async with self._cond:
            try:
                await asyncio.wait_for(self._cond.wait_for(lambda: self.revision > revision), timeout_s)
            except asyncio.TimeoutError:
                return []
        return self.since(revision)
