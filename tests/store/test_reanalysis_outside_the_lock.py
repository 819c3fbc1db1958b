"""Long work (a session edit's re-analysis, a re-fit's re-run) is computed outside the write
transaction: another connection writes meanwhile; a change to what the work was based on is
noticed under the lock and the work redone, or refused with StoreConflict when it keeps changing."""

from __future__ import annotations

from pathlib import Path

import pytest

from puckapp.errors import StoreConflict
from puckapp.store import (SessionEdit, TargetSpec, add_player, create_session, edit_session, exclude_shots,
                           list_audit, list_players, list_shots, open_store)
from puckapp.store import corrections
from puckapp.store.corrections import apply_session_model
from puckapp.store.importer import import_captures

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo" / "captures"


@pytest.fixture
def data(tmp_path):
    path = tmp_path / "data"
    with open_store(path) as s:
        add_player(s, "Alex Tremblay", "L")
        create_session(s, date="2026-11-14", facility="Rink", air_density=1.2883, reference_marker="REF",
                       targets=[TargetSpec("near", (2.0, 6.0, 0.76))])
        import_captures(s, sorted(DEMO.glob("s1_alex_wrist_near_0[1-3]*")), session_id=1, player="Alex Tremblay",
                        shot_type="wrist", target="near")
    return path


def test_another_connection_writes_while_the_edit_re_analyses(data, monkeypatch):
    real = corrections.reanalyse
    written = []

    def reanalyse_while_another_process_writes(store, shot, *args, **kwargs):
        if not written:  # a watch import in another process: a short busy timeout, so a held lock fails it
            with open_store(data, busy_timeout_s=0.2) as other:
                add_player(other, "Sam Okafor", "R")
            written.append(True)
        return real(store, shot, *args, **kwargs)

    monkeypatch.setattr(corrections, "reanalyse", reanalyse_while_another_process_writes)
    with open_store(data) as store:
        before = {s.id: s.prediction.x_cm for s in list_shots(store, 1)}
        res = edit_session(store, 1, SessionEdit(air_density=1.05))
        assert written and res.reanalysed == 3
        assert [p.name for p in list_players(store)] == ["Alex Tremblay", "Sam Okafor"]
        after = {s.id: s.prediction.x_cm for s in list_shots(store, 1)}
        assert all(after[i] != before[i] for i in before if before[i] is not None)


def test_a_change_to_the_session_meanwhile_is_noticed_and_the_work_redone(data, monkeypatch):
    changes = []

    def hook(stage):
        if stage == "computed" and not changes:  # between computing and writing: another process excludes a shot
            with open_store(data) as other:
                exclude_shots(other, [2], "stick hit the boards")
            changes.append(True)

    monkeypatch.setattr(corrections, "_test_hook", hook)
    with open_store(data) as store:
        res = edit_session(store, 1, SessionEdit(air_density=1.05))
        assert changes and res.reanalysed == 3
        shots = {s.id: s for s in list_shots(store, 1)}
        assert shots[2].excluded_by_staff  # the other process's change is kept, not overwritten
        assert all(s.model_options["rho"] == pytest.approx(1.05) for s in shots.values())


def test_when_it_keeps_changing_the_edit_is_refused_and_nothing_changes(data, monkeypatch):
    n = iter(range(100))

    def hook(stage):
        with open_store(data) as other:
            other_shot = 1 + next(n) % 3
            exclude_shots(other, [other_shot], f"change {other_shot}")

    monkeypatch.setattr(corrections, "_test_hook", hook)
    with open_store(data) as store:
        before = {s.id: s.prediction.to_json() for s in list_shots(store, 1)}
        with pytest.raises(StoreConflict, match=r"session edit: session 1 or its shots kept changing .* nothing was "
                                                r"changed, run it again"):
            edit_session(store, 1, SessionEdit(air_density=1.05))
        assert {s.id: s.prediction.to_json() for s in list_shots(store, 1)} == before
        from puckapp.store import get_session
        assert get_session(store, 1).air_density == pytest.approx(1.2883)
        assert not any(e.action == "session.edit" for e in list_audit(store))


def test_a_re_run_with_the_session_model_also_lets_others_write(data, monkeypatch):
    real = corrections.reanalyse
    written = []

    def reanalyse_while_another_process_writes(store, shot, *args, **kwargs):
        if not written:
            with open_store(data, busy_timeout_s=0.2) as other:
                add_player(other, "Sam Okafor", "R")
            written.append(True)
        return real(store, shot, *args, **kwargs)

    monkeypatch.setattr(corrections, "reanalyse", reanalyse_while_another_process_writes)
    with open_store(data) as store:
        assert apply_session_model(store, 1, why="test") == 3 and written
