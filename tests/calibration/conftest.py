"""A synthetic validation study (made once per test run) and a store it is loaded into."""

from __future__ import annotations

import json

import pytest

from puckapp.capture.study import StudySpec, make_study
from puckapp.cli.main import main

STUDY_SEED = StudySpec().seed  # the default (2026): not a seed chosen after seeing results


@pytest.fixture(scope="session")
def study(tmp_path_factory):
    """Two sessions x 24 shots (4 players, L and R, near 6 m and far 10 m) from the independent truth."""
    return make_study(tmp_path_factory.mktemp("study") / "study", StudySpec(seed=STUDY_SEED))


@pytest.fixture(scope="session")
def loaded(study, tmp_path_factory):
    """A data directory with the study loaded through `puckapp study load` (the import path)."""
    data = tmp_path_factory.mktemp("data") / "store"
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(["study", "load", str(study.folder), "--data", str(data), "--json"])
    assert rc == 0
    summary = json.loads(out.getvalue())
    ids = {s["name"]: s["id"] for s in summary["sessions"]}
    return data, ids, summary
