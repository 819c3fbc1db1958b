"""The database schema as an ordered list of migrations; PRAGMA user_version is the schema version.

Migration i (0-based) takes a database at version i to version i + 1. Never edit a released
migration: append a new one. Each runs inside the caller's transaction (no executescript, which
would commit implicitly).
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable

Migration = Callable[[sqlite3.Connection], None]


def _run(conn: sqlite3.Connection, statements: tuple[str, ...]) -> None:
    for sql in statements:
        conn.execute(sql)


V1: tuple[str, ...] = (
    """CREATE TABLE players (
        id INTEGER PRIMARY KEY,
        name TEXT NOT NULL COLLATE NOCASE UNIQUE CHECK (length(trim(name)) > 0),
        hand TEXT NOT NULL CHECK (hand IN ('L', 'R')),
        notes TEXT NOT NULL DEFAULT '',
        created_at TEXT NOT NULL
    )""",
    """CREATE TABLE sessions (
        id INTEGER PRIMARY KEY,
        date TEXT NOT NULL CHECK (date GLOB '[0-9][0-9][0-9][0-9]-[0-9][0-9]-[0-9][0-9]'),
        facility TEXT NOT NULL DEFAULT '',
        temperature_c REAL,
        humidity_pct REAL CHECK (humidity_pct BETWEEN 0 AND 100),
        pressure_pa REAL CHECK (pressure_pa > 0),
        air_density REAL CHECK (air_density > 0),
        reference_marker TEXT,
        notes TEXT NOT NULL DEFAULT '',
        created_at TEXT NOT NULL
    )""",
    """CREATE TABLE targets (
        id INTEGER PRIMARY KEY,
        session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
        name TEXT NOT NULL COLLATE NOCASE,
        dx REAL NOT NULL,
        dy REAL NOT NULL,
        dz REAL NOT NULL,
        diameter_m REAL NOT NULL DEFAULT 0.327 CHECK (diameter_m > 0),
        height_m REAL NOT NULL DEFAULT 0.76 CHECK (height_m > 0),
        UNIQUE (session_id, name),
        UNIQUE (session_id, id)
    )""",
    """CREATE TABLE shots (
        id INTEGER PRIMARY KEY,
        player_id INTEGER NOT NULL REFERENCES players(id),
        session_id INTEGER NOT NULL REFERENCES sessions(id),
        target_id INTEGER NOT NULL,
        shot_type TEXT NOT NULL CHECK (shot_type IN ('wrist', 'slap')),
        capture_sha256 TEXT NOT NULL UNIQUE,
        capture_file TEXT NOT NULL,
        original_name TEXT NOT NULL,
        format TEXT NOT NULL,
        launch_json TEXT NOT NULL DEFAULT '{}',
        prediction_json TEXT,
        measured_json TEXT,
        status TEXT NOT NULL CHECK (status IN ('ok', 'excluded', 'error')),
        exclusions_json TEXT NOT NULL DEFAULT '[]',
        model_options_json TEXT NOT NULL DEFAULT '{}',
        created_at TEXT NOT NULL,
        FOREIGN KEY (session_id, target_id) REFERENCES targets(session_id, id)
    )""",
)

# v2: keep the analysis keys v1 had no column for, remember when results were last re-computed,
# and index the shot lookups by session and player.
V2: tuple[str, ...] = (
    "ALTER TABLE shots ADD COLUMN extra_json TEXT NOT NULL DEFAULT '{}'",
    "ALTER TABLE shots ADD COLUMN updated_at TEXT",
    "UPDATE shots SET updated_at = created_at WHERE updated_at IS NULL",
    "CREATE INDEX shots_by_session ON shots(session_id)",
    "CREATE INDEX shots_by_player ON shots(player_id)",
)

# v3 (issue 9, staff corrections): import batches (undo the last import), the staff's own exclusion
# kept apart from the automatic reasons, an audit log of every change, and remembered UI settings.
V3: tuple[str, ...] = (
    """CREATE TABLE import_batches (
        id INTEGER PRIMARY KEY,
        source TEXT NOT NULL,
        started_at TEXT NOT NULL,
        undone_at TEXT
    )""",
    "ALTER TABLE shots ADD COLUMN batch_id INTEGER REFERENCES import_batches(id)",
    "ALTER TABLE shots ADD COLUMN manual_exclusion TEXT",
    "ALTER TABLE shots ADD COLUMN manual_excluded_at TEXT",
    "CREATE INDEX shots_by_batch ON shots(batch_id)",
    """CREATE TABLE audit_log (
        id INTEGER PRIMARY KEY,
        at TEXT NOT NULL,
        action TEXT NOT NULL,
        entity TEXT NOT NULL,
        entity_ids_json TEXT NOT NULL DEFAULT '[]',
        summary TEXT NOT NULL,
        details_json TEXT NOT NULL DEFAULT '{}'
    )""",
    """CREATE TABLE settings (
        key TEXT PRIMARY KEY,
        value_json TEXT NOT NULL,
        updated_at TEXT NOT NULL
    )""",
    # The highest shot / session id ever given out: ids are never reused after a deletion, so the
    # audit log's "shot 12" always means the same shot.
    "CREATE TABLE id_high_water (name TEXT PRIMARY KEY, value INTEGER NOT NULL)",
    "INSERT INTO id_high_water SELECT 'shots', coalesce(max(id), 0) FROM shots",
    "INSERT INTO id_high_water SELECT 'sessions', coalesce(max(id), 0) FROM sessions",
)

# v4 (issue 11): named model profiles, each a calibration of the flight model to a facility's
# validation shots (parameters, fit statistics, the sessions it was fitted on).
V4_PROFILES: tuple[str, ...] = (
    """CREATE TABLE profiles (
        id INTEGER PRIMARY KEY,
        name TEXT NOT NULL COLLATE NOCASE UNIQUE CHECK (length(trim(name)) > 0),
        parameters_json TEXT NOT NULL,
        fit_json TEXT NOT NULL DEFAULT '{}',
        sessions_json TEXT NOT NULL DEFAULT '[]',
        n_shots INTEGER NOT NULL DEFAULT 0 CHECK (n_shots >= 0),
        notes TEXT NOT NULL DEFAULT '',
        created_at TEXT NOT NULL
    )""",
)

def name_key(name: str) -> str:
    """The identity of a player name: NFC, Unicode case folding, NFC ("ÉMILE" and "émile" are one name)."""
    import unicodedata

    return unicodedata.normalize("NFC", unicodedata.normalize("NFC", name.strip()).casefold())


def _v5_player_name_keys(conn: sqlite3.Connection) -> None:
    """v5 (issue 13): player names unique under Unicode case folding (SQLite's NOCASE folds ASCII only).

    Existing names that already collide keep their rows: the later ones get a key suffixed with
    their id (so the unique index holds) and `puckapp doctor` reports them for renaming.
    """
    conn.execute("ALTER TABLE players ADD COLUMN name_key TEXT")
    seen: set[str] = set()
    for pid, name in conn.execute("SELECT id, name FROM players ORDER BY id").fetchall():
        key = name_key(name)
        if key in seen:
            key = f"{key}\x00{pid}"
        seen.add(key)
        conn.execute("UPDATE players SET name_key = ? WHERE id = ?", (key, pid))
    conn.execute("CREATE UNIQUE INDEX players_by_name_key ON players(name_key)")


# v6 (issue 11, profiles first-class): the model profile a session's imports, watch mode and re-runs
# use (NULL: the shipped default model). A profile in use cannot be deleted (the foreign key).
V6_SESSION_PROFILE: tuple[str, ...] = (
    "ALTER TABLE sessions ADD COLUMN profile_id INTEGER REFERENCES profiles(id)",
)


# v7 (issue 18, one store for several PCs): the audit log names the PC (host name) of each change.
V7_AUDIT_HOST: tuple[str, ...] = (
    "ALTER TABLE audit_log ADD COLUMN host TEXT",
)


MIGRATIONS: tuple[Migration, ...] = (
    lambda conn: _run(conn, V1),
    lambda conn: _run(conn, V2),
    lambda conn: _run(conn, V3),
    lambda conn: _run(conn, V4_PROFILES),
    _v5_player_name_keys,
    lambda conn: _run(conn, V6_SESSION_PROFILE),
    lambda conn: _run(conn, V7_AUDIT_HOST),
)
LATEST_VERSION = len(MIGRATIONS)
