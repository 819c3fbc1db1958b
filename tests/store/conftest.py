"""The store tests' engines: the `store` fixtures of the core store tests open a fresh store on
SQLite (a data directory) and on PostgreSQL (a new database on the test server), so every test of
them runs on both. A test about SQLite's own files is marked `sqlite_only`."""

from __future__ import annotations

from pathlib import Path

import pytest


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "sqlite_only: a test of the SQLite data directory's own files")


@pytest.fixture(params=["sqlite", "postgresql"])
def engine(request: pytest.FixtureRequest) -> str:
    """The store engine the test runs on (`store` fixtures open_engine_store with it)."""
    if request.param == "postgresql" and request.node.get_closest_marker("sqlite_only"):
        pytest.skip("about SQLite's data directory (files beside the database)")
    return request.param


@pytest.fixture
def open_engine_store(engine: str, request: pytest.FixtureRequest):
    """open(tmp_dir) -> a fresh Store on the test's engine (PostgreSQL: its own new database)."""
    def open_(data_dir: Path):
        from puckapp.store import open_store

        if engine == "sqlite":
            return open_store(data_dir)
        from puckapp.store.admin import init_store

        server = request.getfixturevalue("pg_server")
        url = server.new_database()
        init_store(url)
        return open_store(url, local_dir=data_dir)
    return open_
