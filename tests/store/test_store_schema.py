"""Schema creation, migration of an older database, connection settings, data-dir resolution, bad files."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from puckapp.errors import PuckappError
from puckapp.store.engine import StoreReadOnly
from puckapp.store import LATEST_VERSION, get_session, list_players, list_shots, open_store, resolve_data_dir
from puckapp.store import db as dbmod
from puckapp.store import schema

# A frozen copy of the version-1 schema as released: if MIGRATIONS[0] is ever edited, databases
# created by the old release would no longer match what later migrations expect.
V1_DDL = """
CREATE TABLE players (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL COLLATE NOCASE UNIQUE CHECK (length(trim(name)) > 0),
    hand TEXT NOT NULL CHECK (hand IN ('L', 'R')),
    notes TEXT NOT NULL DEFAULT '',
    created_at TEXT NOT NULL
);
CREATE TABLE sessions (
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
);
CREATE TABLE targets (
    id INTEGER PRIMARY KEY,
    session_id INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    name TEXT NOT NULL COLLATE NOCASE,
    dx REAL NOT NULL, dy REAL NOT NULL, dz REAL NOT NULL,
    diameter_m REAL NOT NULL DEFAULT 0.327 CHECK (diameter_m > 0),
    height_m REAL NOT NULL DEFAULT 0.76 CHECK (height_m > 0),
    UNIQUE (session_id, name),
    UNIQUE (session_id, id)
);
CREATE TABLE shots (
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
);
INSERT INTO players VALUES (1, 'Ann', 'L', 'old', '2023-01-01T00:00:00+00:00');
INSERT INTO sessions VALUES (1, '2023-01-02', 'Rink', 5, 50, 101325, 1.27, 'REF', '', '2023-01-02T00:00:00+00:00');
INSERT INTO targets VALUES (1, 1, 'near', 2.0, 7.5, 0.76, 0.327, 0.76);
INSERT INTO shots (id, player_id, session_id, target_id, shot_type, capture_sha256, capture_file,
    original_name, format, launch_json, prediction_json, status, exclusions_json, model_options_json, created_at)
    VALUES (1, 1, 1, 1, 'wrist', 'abc', 'captures/abc.c3d', 't1.c3d', 'c3d', '{"speed": 20.0}',
    '{"x_m": 0.1}', 'ok', '[]', '{"magnus": false}', '2023-01-02T10:00:00+00:00');
PRAGMA user_version = 1;
"""


def _make_v1(data_dir: Path) -> Path:
    data_dir.mkdir(parents=True, exist_ok=True)
    path = data_dir / "puckapp.sqlite3"
    conn = sqlite3.connect(path)
    conn.executescript(V1_DDL)
    conn.close()
    return path


def test_new_database_has_latest_schema_and_connection_settings(tmp_path: Path) -> None:
    with open_store(tmp_path / "d") as store:
        assert store.schema_version() == LATEST_VERSION == len(schema.MIGRATIONS)
        assert store.conn.execute("PRAGMA journal_mode").scalar() == "wal"
        assert store.conn.execute("PRAGMA foreign_keys").scalar() == 1
        assert store.conn.execute("PRAGMA busy_timeout").scalar() >= 5000
        tables = {r["name"] for r in store.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"players", "sessions", "targets", "shots"} <= tables
    assert (tmp_path / "d" / "puckapp.sqlite3").is_file()


def test_v1_database_is_migrated_with_data_kept(tmp_path: Path) -> None:
    _make_v1(tmp_path)
    with open_store(tmp_path) as store:
        assert store.schema_version() == LATEST_VERSION
        assert [p.name for p in list_players(store)] == ["Ann"]
        assert get_session(store, 1).target("NEAR").offset == (2.0, 7.5, 0.76)
        (shot,) = list_shots(store)
        assert shot.launch == {"speed": 20.0} and shot.model_options == {"magnus": False}
        assert shot.extra == {} and shot.updated_at == "2023-01-02T10:00:00+00:00"
        indexes = {r["name"] for r in store.conn.execute("SELECT name FROM sqlite_master WHERE type='index'")}
        assert {"shots_by_session", "shots_by_player"} <= indexes
    # Re-opening a migrated database is a no-op.
    with open_store(tmp_path) as store:
        assert store.schema_version() == LATEST_VERSION


def test_failed_migration_rolls_back_completely(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _make_v1(tmp_path)

    def broken(conn: sqlite3.Connection) -> None:
        conn.execute("ALTER TABLE shots ADD COLUMN half_done TEXT")
        raise RuntimeError("boom")

    monkeypatch.setattr(dbmod, "MIGRATIONS", (*schema.MIGRATIONS, broken))
    monkeypatch.setattr(dbmod, "LATEST_VERSION", len(schema.MIGRATIONS) + 1)
    with pytest.raises(RuntimeError, match="boom"):
        open_store(tmp_path)
    conn = sqlite3.connect(tmp_path / "puckapp.sqlite3")
    assert conn.execute("PRAGMA user_version").fetchone()[0] == 1
    columns = {r[1] for r in conn.execute("PRAGMA table_info(shots)")}
    assert "half_done" not in columns and "extra_json" not in columns  # v2 step rolled back as well
    conn.close()


def test_newer_schema_is_refused(tmp_path: Path) -> None:
    open_store(tmp_path).close()
    conn = sqlite3.connect(tmp_path / "puckapp.sqlite3")
    conn.execute(f"PRAGMA user_version = {LATEST_VERSION + 5}")
    conn.close()
    with pytest.raises(PuckappError, match="newer than this puckapp"):
        open_store(tmp_path)


def test_corrupt_database_file_gives_clear_error(tmp_path: Path) -> None:
    (tmp_path / "puckapp.sqlite3").write_bytes(b"this is not sqlite at all " * 200)
    with pytest.raises(PuckappError, match="corrupt or not a puckapp database") as info:
        open_store(tmp_path)
    assert str(tmp_path / "puckapp.sqlite3") in str(info.value)
    assert "\n" not in str(info.value)


def test_foreign_sqlite_file_is_refused(tmp_path: Path) -> None:
    conn = sqlite3.connect(tmp_path / "puckapp.sqlite3")
    conn.execute("CREATE TABLE something_else (x)")
    conn.commit()
    conn.close()
    with pytest.raises(PuckappError, match="not a puckapp database"):
        open_store(tmp_path)


def test_resolve_data_dir_precedence(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(dbmod, "default_data_dir", lambda: tmp_path / "platform")
    monkeypatch.delenv("PUCKAPP_DATA", raising=False)
    assert resolve_data_dir(None) == tmp_path / "platform"
    monkeypatch.setenv("PUCKAPP_DATA", str(tmp_path / "env"))
    assert resolve_data_dir(None) == tmp_path / "env"
    assert resolve_data_dir(str(tmp_path / "cli")) == tmp_path / "cli"
    monkeypatch.setenv("PUCKAPP_DATA", "")
    assert resolve_data_dir(None) == tmp_path / "platform"
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert resolve_data_dir("~/x") == tmp_path / "home" / "x"


def test_default_data_dir_is_platformdirs_user_data_dir() -> None:
    import platformdirs

    assert dbmod.default_data_dir() == Path(platformdirs.user_data_dir("puckapp", appauthor=False))


def test_missing_data_dir_is_created_only_when_its_parent_exists(tmp_path: Path) -> None:
    open_store(tmp_path / "new").close()
    assert (tmp_path / "new" / "puckapp.sqlite3").is_file()
    with pytest.raises(PuckappError, match=r"does not exist and its parent .*missing does not exist"):
        open_store(tmp_path / "missing" / "data")
    assert not (tmp_path / "missing").exists()
    open_store(tmp_path / "a" / "b" / "c", create_parents=True).close()
    assert (tmp_path / "a" / "b" / "c" / "puckapp.sqlite3").is_file()


def test_read_only_open_of_missing_dir_creates_nothing(tmp_path: Path) -> None:
    with open_store(tmp_path / "nothing", create=False) as store:
        assert store.ephemeral and list_players(store) == []
        with pytest.raises(StoreReadOnly):
            store.conn.execute("INSERT INTO players (name, hand, created_at) VALUES ('a', 'L', 'x')")
    assert not (tmp_path / "nothing").exists()


def test_file_where_data_dir_is_expected(tmp_path: Path) -> None:
    (tmp_path / "afile").write_text("x")
    with pytest.raises(PuckappError, match="is not a directory"):
        open_store(tmp_path / "afile")
    with pytest.raises(PuckappError, match="is not a directory"):
        open_store(tmp_path / "afile", create=False)
    with pytest.raises(PuckappError, match="parent .*afile is not a directory"):
        open_store(tmp_path / "afile" / "data")
