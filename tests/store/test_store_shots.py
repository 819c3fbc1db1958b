"""Shot import (copy + row, all or nothing), duplicate detection, lookups and re-stored results."""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from puckapp.errors import PuckappError
from puckapp.store import (
    Store,
    TargetSpec,
    add_player,
    add_shot,
    capture_path_for,
    cleanup_captures,
    create_session,
    delete_shot,
    get_shot,
    list_shots,
    open_store,
    set_shot_status,
    update_shot_results,
)
from puckapp.store import shots as shotsmod

ANALYSIS = {
    "format": "C3D",
    "launch": {"position_m": np.array([0.1, 0.2, 0.03]), "speed_m_s": np.float64(27.5), "spin_rad_s": 60.0},
    "prediction": {"x_m": -0.05, "z_m": 0.81, "radial": 0.094, "time": 0.33, "hit_ice": False},
    "measured": None,
    "status": "ok",
    "exclusions": [],
    "residual_rms_m": 0.002,
}
OPTIONS = {"magnus": False, "aero": True, "scales": {"drag": 1.0}, "coefficients": "default"}


@pytest.fixture
def store(tmp_path: Path, open_engine_store) -> Iterator[Store]:
    with open_engine_store(tmp_path / "data") as s:
        add_player(s, "Ann", "L")
        add_player(s, "Ben", "R")
        create_session(s, date="2024-01-31", targets=[TargetSpec("near", (2, 7.5, 0.76)),
                                                      TargetSpec("far", (2, 15, 0.76))])
        create_session(s, date="2024-02-01", targets=[TargetSpec("near", (0, 7.5, 0))])
        yield s


def _capture(tmp_path: Path, content: bytes, name: str = "trial.c3d") -> Path:
    path = tmp_path / "incoming" / name
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(content)
    return path


def _import(store: Store, cap: Path, **kw) -> int:
    args = dict(player="Ann", session_id=1, shot_type="wrist", target="near", capture_path=cap,
                analysis=ANALYSIS, model_options=OPTIONS)
    args.update(kw)
    return add_shot(store, **args)


def _capture_files(store: Store) -> list[str]:
    """The stored capture files: the captures/ folder (SQLite) or the captures table (PostgreSQL)."""
    if store.is_pg:
        rows = store.conn.execute("SELECT c.sha256, s.capture_file FROM captures c "
                                  "LEFT JOIN shots s ON s.capture_sha256 = c.sha256")
        return sorted(Path(r["capture_file"]).name if r["capture_file"] else r["sha256"] for r in rows)
    return sorted(os.listdir(store.captures_dir)) if store.captures_dir.exists() else []


def test_add_shot_copies_capture_and_stores_analysis(store: Store, tmp_path: Path) -> None:
    content = b"C3D-bytes" * 1000
    cap = _capture(tmp_path, content, "Trial 01.C3D")
    shot_id = _import(store, cap, player="ben", target="FAR", shot_type="Slap")
    shot = get_shot(store, shot_id)
    sha = hashlib.sha256(content).hexdigest()
    assert (shot.player, shot.session_id, shot.target, shot.shot_type) == ("Ben", 1, "far", "slap")
    assert shot.capture_sha256 == sha and shot.capture_file == f"captures/{sha}.c3d"
    assert shot.original_name == "Trial 01.C3D" and shot.format == "c3d"
    assert capture_path_for(store, shot).read_bytes() == content
    assert capture_path_for(store, shot_id) == store.data_dir / "captures" / f"{sha}.c3d"
    assert shot.launch == {"position_m": [0.1, 0.2, 0.03], "speed_m_s": 27.5, "spin_rad_s": 60.0}
    assert shot.prediction == ANALYSIS["prediction"] and shot.measured is None
    assert shot.status == "ok" and shot.exclusions == ()
    assert shot.model_options == OPTIONS and shot.extra == {"residual_rms_m": 0.002}
    assert _capture_files(store) == [f"{sha}.c3d"]  # no temp file left
    assert json.loads(json.dumps(shot.to_dict()))["target"] == "far"


def test_same_capture_twice_is_detected(store: Store, tmp_path: Path) -> None:
    first = _import(store, _capture(tmp_path, b"same", "a.c3d"))
    again = _capture(tmp_path, b"same", "renamed.c3d")
    with pytest.raises(PuckappError, match=f"capture already imported as shot {first}") as info:
        _import(store, again, session_id=2)
    assert str(again) in str(info.value)
    assert len(list_shots(store)) == 1 and len(_capture_files(store)) == 1


def test_unknown_names_are_rejected_before_copying(store: Store, tmp_path: Path) -> None:
    cap = _capture(tmp_path, b"x")
    with pytest.raises(PuckappError, match="no player named 'Zed'; known: Ann, Ben"):
        _import(store, cap, player="Zed")
    with pytest.raises(PuckappError, match="^no session 9$"):
        _import(store, cap, session_id=9)
    with pytest.raises(PuckappError, match="^session 2 has no target 'far'; its targets: near$"):
        _import(store, cap, session_id=2, target="far")
    with pytest.raises(PuckappError, match="shot type must be one of wrist, slap"):
        _import(store, cap, shot_type="snap")
    with pytest.raises(PuckappError, match="no such capture file"):
        _import(store, tmp_path / "nope.c3d")
    with pytest.raises(PuckappError, match="shot status must be one of"):
        _import(store, cap, analysis={"status": "great"})
    assert list_shots(store) == [] and _capture_files(store) == []


@pytest.mark.parametrize("stage", ["copied", "inserted", "renamed"])
def test_failure_at_any_stage_leaves_nothing(store: Store, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch, stage: str) -> None:
    cap = _capture(tmp_path, b"payload")

    def fail(at: str) -> None:
        if at == stage:
            raise RuntimeError(f"simulated crash after {at}")

    monkeypatch.setattr(shotsmod, "_test_hook", fail)
    with pytest.raises(RuntimeError, match=f"simulated crash after {stage}"):
        _import(store, cap)
    assert list_shots(store) == [] and _capture_files(store) == []
    assert not store.conn.in_transaction
    monkeypatch.setattr(shotsmod, "_test_hook", None)
    shot_id = _import(store, cap)  # the same file imports fine afterwards
    assert capture_path_for(store, shot_id).read_bytes() == b"payload"


@pytest.mark.sqlite_only
def test_failing_rename_rolls_back_the_row(store: Store, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def no_replace(src: object, dst: object) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(shotsmod.os, "replace", no_replace)
    with pytest.raises(PuckappError, match="cannot move the capture .*Permission denied"):
        _import(store, _capture(tmp_path, b"z"))
    assert list_shots(store) == [] and _capture_files(store) == []


@pytest.mark.sqlite_only
def test_failing_copy_leaves_no_temp(store: Store, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real_copy = shotsmod._copy_and_hash

    def half_copy(src: Path, dst: Path) -> str:
        dst.write_bytes(b"partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(shotsmod, "_copy_and_hash", half_copy)
    with pytest.raises(PuckappError, match="cannot copy the capture into .*No space left on device"):
        _import(store, _capture(tmp_path, b"c"))
    assert list_shots(store) == [] and _capture_files(store) == []
    monkeypatch.setattr(shotsmod, "_copy_and_hash", real_copy)
    assert _import(store, _capture(tmp_path, b"c")) >= 1


def test_add_shot_inside_open_transaction_is_a_programming_error(store: Store, tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="own transaction"):
        with store.transaction():
            _import(store, _capture(tmp_path, b"t"))
    assert list_shots(store) == []


@pytest.mark.sqlite_only
def test_orphan_copy_from_interrupted_import_does_not_block(store: Store, tmp_path: Path) -> None:
    content = b"orphaned"
    sha = hashlib.sha256(content).hexdigest()
    store.captures_dir.mkdir()
    (store.captures_dir / f"{sha}.c3d").write_bytes(content)  # renamed, then killed before commit
    shot_id = _import(store, _capture(tmp_path, content))
    assert capture_path_for(store, shot_id).read_bytes() == content
    assert _capture_files(store) == [f"{sha}.c3d"]


@pytest.mark.sqlite_only
def test_cleanup_captures_removes_only_leftovers(store: Store, tmp_path: Path) -> None:
    kept = _import(store, _capture(tmp_path, b"kept"))
    orphan = store.captures_dir / ("0" * 64 + ".c3d")
    orphan.write_bytes(b"o")
    old_tmp = store.captures_dir / ".incoming-old.c3d"
    new_tmp = store.captures_dir / ".incoming-new.c3d"
    old_tmp.write_bytes(b"t")
    new_tmp.write_bytes(b"t")
    hour_ago = time.time() - 7200
    os.utime(old_tmp, (hour_ago, hour_ago))
    removed = cleanup_captures(store)
    assert sorted(p.name for p in removed) == sorted([orphan.name, old_tmp.name])
    assert capture_path_for(store, kept).exists() and new_tmp.exists()


def test_list_shots_filters(store: Store, tmp_path: Path) -> None:
    a1 = _import(store, _capture(tmp_path, b"1"))
    b1 = _import(store, _capture(tmp_path, b"2"), player="Ben")
    a2 = _import(store, _capture(tmp_path, b"3"), session_id=2, analysis={"exclusions": ["occluded"]})
    assert [s.id for s in list_shots(store)] == [a1, b1, a2]
    assert [s.id for s in list_shots(store, session_id=1)] == [a1, b1]
    assert [s.id for s in list_shots(store, player="ann")] == [a1, a2]
    assert [s.id for s in list_shots(store, session_id=1, player="Ben")] == [b1]
    assert [s.id for s in list_shots(store, status="excluded")] == [a2]
    assert get_shot(store, a2).exclusions == ("occluded",)
    with pytest.raises(PuckappError, match="no player named 'Zed'"):
        list_shots(store, player="Zed")
    with pytest.raises(PuckappError, match="^no shot 99$"):
        get_shot(store, 99)


def test_update_shot_results_replaces_given_keys_only(store: Store, tmp_path: Path) -> None:
    shot_id = _import(store, _capture(tmp_path, b"u"), analysis={**ANALYSIS, "measured": {"x_m": 0.0, "z_m": 0.8}})
    before = get_shot(store, shot_id)
    new_prediction = {"x_m": 0.02, "z_m": 0.79, "radial": 0.03, "time": 0.31, "hit_ice": False}
    new_options = {**OPTIONS, "magnus": True}
    after = update_shot_results(store, shot_id, {"prediction": new_prediction, "solver_steps": 812}, new_options)
    assert after.prediction == new_prediction and after.model_options == new_options
    assert after.launch == before.launch and after.measured == {"x_m": 0.0, "z_m": 0.8}
    assert after.extra == {"residual_rms_m": 0.002, "solver_steps": 812}
    assert after.capture_sha256 == before.capture_sha256 and after.created_at == before.created_at
    kept = update_shot_results(store, shot_id, {"status": "error", "exclusions": "solver diverged"})
    assert kept.model_options == new_options and (kept.status, kept.exclusions) == ("error", ("solver diverged",))
    excluded = set_shot_status(store, shot_id, "excluded", ["stick contact"])
    assert (excluded.status, excluded.exclusions) == ("excluded", ("stick contact",))
    assert set_shot_status(store, shot_id, "ok").exclusions == ()
    with pytest.raises(PuckappError, match="no shot 42"):
        update_shot_results(store, 42, {"status": "ok"})


def test_non_json_analysis_is_rejected_cleanly(store: Store, tmp_path: Path) -> None:
    with pytest.raises(PuckappError, match="cannot store launch state as JSON"):
        _import(store, _capture(tmp_path, b"j"), analysis={"launch": {"f": object()}})
    with pytest.raises(PuckappError, match="prediction must be a mapping"):
        _import(store, _capture(tmp_path, b"j"), analysis={"prediction": [1, 2]})
    nan_id = _import(store, _capture(tmp_path, b"k"), analysis={"prediction": {"x_m": float("nan")}})
    assert get_shot(store, nan_id).prediction == {"x_m": None}
    assert len(list_shots(store)) == 1


def test_delete_shot_removes_copy(store: Store, tmp_path: Path) -> None:
    shot_id = _import(store, _capture(tmp_path, b"d"))
    path = capture_path_for(store, shot_id)
    delete_shot(store, shot_id)
    assert not path.exists() and list_shots(store) == []
