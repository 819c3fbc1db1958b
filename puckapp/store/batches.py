"""Import batches: every `puckapp import`, TUI import run and watched file is one batch, so the last
import can be undone as a whole (store.corrections.undo_import)."""

from __future__ import annotations

from dataclasses import dataclass

from puckapp.store.db import Store, utc_now

SOURCES: tuple[str, ...] = ("import", "tui", "watch", "demo")


@dataclass(frozen=True)
class Batch:
    """A batch with the shots it still holds (undone batches hold none)."""

    id: int
    source: str
    started_at: str
    undone_at: str | None
    shot_ids: tuple[int, ...]

    def to_dict(self) -> dict:
        return {"id": self.id, "source": self.source, "started_at": self.started_at,
                "undone_at": self.undone_at, "shot_ids": list(self.shot_ids)}


def new_batch(store: Store, source: str = "import") -> int:
    """Open a new batch (a row only; shots name it through add_shot(batch_id=...))."""
    with store.transaction() as conn:
        return int(conn.execute("INSERT INTO import_batches (source, started_at) VALUES (?, ?) RETURNING id",
                                (source if source in SOURCES else "import", utc_now())).scalar())


def get_batch(store: Store, batch_id: int) -> Batch | None:
    row = store.conn.execute("SELECT id, source, started_at, undone_at FROM import_batches WHERE id = ?",
                             (int(batch_id),)).fetchone()
    if row is None:
        return None
    ids = tuple(r["id"] for r in store.conn.execute("SELECT id FROM shots WHERE batch_id = ? ORDER BY id",
                                                    (row["id"],)))
    return Batch(row["id"], row["source"], row["started_at"], row["undone_at"], ids)


def last_batch(store: Store) -> Batch | None:
    """The newest batch that still holds shots (an import whose every file failed is skipped)."""
    row = store.conn.execute("SELECT b.id FROM import_batches b WHERE b.undone_at IS NULL AND EXISTS "
                             "(SELECT 1 FROM shots s WHERE s.batch_id = b.id) ORDER BY b.id DESC LIMIT 1"
                             ).fetchone()
    return None if row is None else get_batch(store, row["id"])
