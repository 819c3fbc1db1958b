"""Suite-wide options: `--long` runs the long tests (thousands of fuzz cases); CI runs the short forms."""

from __future__ import annotations

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--long", action="store_true", default=False,
                     help="also run the long tests (marker 'long'), e.g. 2000 fuzz cases per capture format")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "long: a long test, run only with --long")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--long"):
        return
    skip = pytest.mark.skip(reason="long test: run with --long")
    for item in items:
        if "long" in item.keywords:
            item.add_marker(skip)


# ------------------------------------------------------------------ model profiles (issue 11)
# A small validation study (two players, L and R; two sessions of 12 shots with measured positions)
# loaded once per test run, and a copy of it per test with a model profile stored.
PROFILE = {"cl_scale": 1.23, "cd_scale": 1.0, "cm_scale": 1.0, "magnus": True, "magnus_k": 0.2}


@pytest.fixture(scope="session")
def small_study_template(tmp_path_factory):
    """(data dir, {"A": id, "B": id}, study): `puckapp study load` of a 2 x 12-shot study (seed 7)."""
    import contextlib
    import io
    import json

    from puckapp.capture.study import DEFAULT_PLAYERS, StudySpec, make_study
    from puckapp.cli.main import main

    root = tmp_path_factory.mktemp("small_study")
    study = make_study(root / "study", StudySpec(seed=7, players=DEFAULT_PLAYERS[:2]))
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["study", "load", str(study.folder), "--data", str(root / "data"), "--json"]) == 0
    ids = {s["name"]: s["id"] for s in json.loads(out.getvalue())["sessions"]}
    return root / "data", ids, study


@pytest.fixture
def profile_store(small_study_template, tmp_path):
    """A copy of the small study's store with the model profile 'rink' (PROFILE) stored:
    (data dir, session ids, the Profile)."""
    import shutil

    from puckapp.store import open_store
    from puckapp.store.profiles import add_profile

    template, ids, _ = small_study_template
    data = tmp_path / "data"
    shutil.copytree(template, data)
    with open_store(data) as store:
        profile = add_profile(store, "rink", PROFILE, fit={"mae_after_cm": 0.3, "cv_mae_cm": 0.35},
                              session_ids=[ids["A"]], n_shots=12)
    return data, ids, profile


# ------------------------------------------------------------------ PostgreSQL (issue 18)
# One throwaway server per test process (each xdist worker its own dir and port), a fresh database
# per test. Skipped only when no PostgreSQL server binaries exist and no package manager could add them.

@pytest.fixture(scope="session")
def pg_server():
    """A running PgServer (tests/pgserver.py), stopped at the end of the session."""
    import shutil as _shutil

    from pgserver import PgServer, find_bin

    bindir = find_bin()
    if bindir is None:
        if _shutil.which("apt-get"):
            pytest.fail("PostgreSQL server binaries (initdb, pg_ctl) are missing: apt-get install postgresql")
        pytest.skip("no PostgreSQL server (initdb, pg_ctl) on this machine and no apt-get to install it")
    server = PgServer(bindir)
    server.start()
    try:
        yield server
    finally:
        server.cleanup()


@pytest.fixture
def pg_url(pg_server) -> str:
    """The URL of a new, empty database on the test server (no schema yet)."""
    return pg_server.new_database()
