"""What the data directory remembers between runs: the last session, player, shot type and target,
the import, watch and reports folders, the watch settle time. One JSON value per key."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store.db import Store, from_json, to_json, utc_now

# The keys the TUI and the commands use (any other key is refused, so a typo cannot hide a setting).
KEYS: tuple[str, ...] = ("last_session", "last_player", "last_shot_type", "last_target",
                         "import_folder", "watch_folder", "reports_folder", "watch_settle_s",
                         "watch_first_seen", "shooting_order")


def _check(key: str) -> str:
    if key not in KEYS:
        raise PuckappError(f"unknown setting {key!r}; known: {', '.join(KEYS)}")
    return key


_DAMAGED = object()


def _value(text: str | None) -> Any:
    """A stored value, or _DAMAGED: a remembered choice that cannot be read is as if never made."""
    try:
        return from_json(text, _DAMAGED)
    except (TypeError, ValueError):
        return _DAMAGED


def get_setting(store: Store, key: str, default: Any = None) -> Any:
    row = store.conn.execute("SELECT value_json FROM settings WHERE key = ?", (_check(key),)).fetchone()
    value = _DAMAGED if row is None else _value(row["value_json"])
    return default if value is _DAMAGED else value


def all_settings(store: Store) -> dict[str, Any]:
    rows = store.conn.execute("SELECT key, value_json FROM settings").fetchall()
    values = {r["key"]: _value(r["value_json"]) for r in rows if r["key"] in KEYS}
    return {k: v for k, v in values.items() if v is not _DAMAGED}


def set_settings(store: Store, values: Mapping[str, Any]) -> None:
    """Remember several values at once (None forgets a key); one transaction. No-op on a read-only store."""
    if store.ephemeral:
        return
    for key in values:
        _check(key)
    with store.transaction() as conn:
        for key, value in values.items():
            if value is None:
                conn.execute("DELETE FROM settings WHERE key = ?", (key,))
            else:
                conn.execute("INSERT INTO settings (key, value_json, updated_at) VALUES (?, ?, ?) "
                             "ON CONFLICT(key) DO UPDATE SET value_json = excluded.value_json, "
                             "updated_at = excluded.updated_at", (key, to_json(value, key), utc_now()))


def set_setting(store: Store, key: str, value: Any) -> None:
    set_settings(store, {key: value})
