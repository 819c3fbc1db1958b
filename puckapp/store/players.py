"""Players: add, list, look up by name or id, edit, delete (refused while they have shots unless forced).

Names are unique and looked up under Unicode case folding and NFC (schema v5's name_key), so "ÉMILE"
and "émile" are one player; names hold no control characters (models.check_name).
"""

from __future__ import annotations

import unicodedata
from collections.abc import Mapping
from typing import Any

from puckapp.errors import PuckappError
from puckapp.store.db import Store, utc_now
from puckapp.store.models import Player, check_hand, check_name, check_text
from puckapp.store.schema import name_key

_SELECT = """SELECT p.id, p.name, p.hand, p.notes, p.created_at,
                    (SELECT count(*) FROM shots s WHERE s.player_id = p.id) AS n_shots
             FROM players p"""


def _row(row: Mapping[str, Any]) -> Player:
    return Player(id=row["id"], name=row["name"], hand=row["hand"], notes=row["notes"],
                  created_at=row["created_at"], n_shots=int(row["n_shots"]))


def name_sort_key(name: str) -> tuple[str, str, str]:
    """Sort key of a name: NFC, casefolded, accents set aside first, so "Élodie" sorts with E."""
    nfc = unicodedata.normalize("NFC", name)
    folded = nfc.casefold()
    base = "".join(c for c in unicodedata.normalize("NFD", folded) if not unicodedata.combining(c))
    return base, folded, nfc


def list_players(store: Store) -> list[Player]:
    """All players ordered by name (Unicode-aware: name_sort_key), each with its shot count."""
    players = [_row(r) for r in store.conn.execute(_SELECT + " ORDER BY p.id")]
    return sorted(players, key=lambda p: (name_sort_key(p.name), p.id))


def find_player(store: Store, name: str) -> Player | None:
    """The player with this name (ignoring case, any script, and Unicode normal form), or None."""
    key = name_key(str(name))
    row = store.conn.execute(_SELECT + " WHERE p.name_key = ? OR (p.name_key IS NULL AND p.name = ?)",
                             (key, str(name).strip())).fetchone()
    return _row(row) if row else None


def get_player(store: Store, player: str | int | Player) -> Player:
    """A player by name (case-insensitive), id (int) or Player; PuckappError listing the known names."""
    if isinstance(player, Player):
        player = player.id
    if isinstance(player, int) and not isinstance(player, bool):
        row = store.conn.execute(_SELECT + " WHERE p.id = ?", (player,)).fetchone()
        if row is None:
            raise PuckappError(f"no player with id {player}")
        return _row(row)
    found = find_player(store, str(player))
    if found is None:
        names = [p.name for p in list_players(store)]
        known = ", ".join(names[:20]) + (f", ... ({len(names)} in all)" if len(names) > 20 else "")
        raise PuckappError(f"no player named '{player}'; " + (f"known: {known}" if known else "no players yet"))
    return found


def add_player(store: Store, name: str, hand: str, notes: str = "") -> Player:
    """Create a player; names are unique ignoring case."""
    name = check_name(name, "player name")
    hand = check_hand(hand)
    notes = check_text(notes, "notes")
    with store.transaction() as conn:
        existing = find_player(store, name)
        if existing is not None:
            raise PuckappError(f"a player named '{existing.name}' already exists")
        player_id = int(conn.execute("INSERT INTO players (name, hand, notes, created_at, name_key) "
                                     "VALUES (?, ?, ?, ?, ?) RETURNING id",
                                     (name, hand, notes, utc_now(), name_key(name))).scalar())
        from puckapp.store import audit
        audit.record(conn, "player.add", "player", [player_id], f"added player {name} (shoots {hand})",
                     {"name": name, "hand": hand, "notes": notes})
    return get_player(store, player_id)


def edit_player(store: Store, player: str | int | Player, *, name: str | None = None,
                hand: str | None = None, notes: str | None = None) -> Player:
    """Rename and/or change hand or notes; fields left None are kept."""
    with store.transaction() as conn:
        current = get_player(store, player)
        new_name = current.name if name is None else check_name(name, "player name")
        new_hand = current.hand if hand is None else check_hand(hand)
        new_notes = current.notes if notes is None else check_text(notes, "notes")
        clash = find_player(store, new_name)
        if clash is not None and clash.id != current.id:
            raise PuckappError(f"a player named '{clash.name}' already exists")
        conn.execute("UPDATE players SET name = ?, hand = ?, notes = ?, name_key = ? WHERE id = ?",
                     (new_name, new_hand, new_notes, name_key(new_name), current.id))
        from puckapp.store import audit
        audit.record(conn, "player.edit", "player", [current.id],
                     f"edited player {current.name}" + (f" → {new_name}" if new_name != current.name else ""),
                     {"before": current.to_dict(), "after": {"name": new_name, "hand": new_hand, "notes": new_notes}})
    from puckapp.store.sidecar import player_shot_ids, refresh_sidecars

    refresh_sidecars(store, player_shot_ids(store, current.id))
    return get_player(store, current.id)


def delete_player(store: Store, player: str | int | Player, *, force: bool = False) -> int:
    """Delete a player; with shots it is refused unless force=True, which deletes the shots too.

    Returns the number of shots deleted. Their capture files are removed after the commit.
    """
    from puckapp.store.shots import _delete_shot_rows, _unlink_captures

    with store.transaction() as conn:
        current = get_player(store, player)
        if current.n_shots and not force:
            raise PuckappError(f"player '{current.name}' has {current.n_shots} shot(s); "
                               "delete with force (--force) to remove them too")
        files = _delete_shot_rows(conn, "player_id = ?", (current.id,))
        conn.execute("DELETE FROM players WHERE id = ?", (current.id,))
        from puckapp.store import audit
        audit.record(conn, "player.delete", "player", [current.id],
                     f"deleted player {current.name} and {len(files)} shot(s)", {"name": current.name})
    _unlink_captures(store, files)
    return len(files)
