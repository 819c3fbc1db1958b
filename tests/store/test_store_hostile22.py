"""Issue 22 in the store: assignment files beside the captures, rebuilding from them, privacy of a new
data directory, a partial watched shot never left beside its completed duplicate, and partial captures
found by doctor."""

from __future__ import annotations

import json
import os
import shutil
import stat
from pathlib import Path

import pytest

from puckapp.cli.main import main
from puckapp.store import (TargetSpec, add_player, create_session, exclude_shots, list_shots, move_shots,
                           open_store)
from puckapp.store.doctor import check_store, repair_store
from puckapp.store.importer import import_captures
from puckapp.store.sidecar import read_sidecar, sidecar_path
from puckapp.store.watch import Assignment, FolderWatcher, import_watched

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo" / "captures"
ALEX = Assignment(1, "Alex Tremblay", "wrist", "near")


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def settled(w: FolderWatcher, clock: Clock) -> list[Path]:
    w.poll()
    clock.t += 1.0
    return w.poll()


@pytest.fixture
def store(tmp_path):
    with open_store(tmp_path / "data") as s:
        add_player(s, "Alex Tremblay", "L")
        add_player(s, "Sam Okafor", "R")
        create_session(s, date="2026-11-14", reference_marker="REF", facility="Rink A",
                       targets=[TargetSpec("near", (2.0, 6.0, 0.76)), TargetSpec("far", (2.0, 13.5, 0.76))])
        yield s


def _import(store, pattern: str, player: str = "Alex Tremblay", target: str = "near"):
    files = sorted(DEMO.glob(pattern))
    return import_captures(store, files, session_id=1, player=player, shot_type="wrist", target=target)


# ------------------------------------------------------------------------------ assignment files

def test_every_stored_capture_has_its_assignment_beside_it_and_corrections_update_it(store):
    outs = _import(store, "s1_alex_wrist_near_0[123]*")
    shots = list_shots(store)
    assert len(shots) == 3
    for s in shots:
        doc = read_sidecar(sidecar_path(store.data_dir, s.capture_file))
        assert (doc["shot_id"], doc["player"]["name"], doc["session"]["id"], doc["target"]["name"]) == \
            (s.id, "Alex Tremblay", 1, "near")
        assert doc["session"]["facility"] == "Rink A" and len(doc["session"]["targets"]) == 2
        assert doc["first_seen"] == s.created_at and doc["staff_exclusion"] is None
    first, second = outs[0].shot_id, outs[1].shot_id
    exclude_shots(store, [first], "stick broke")
    move_shots(store, [second], player="Sam Okafor")
    one = read_sidecar(sidecar_path(store.data_dir, shots[0].capture_file))
    two = read_sidecar(sidecar_path(store.data_dir, shots[1].capture_file))
    assert one["staff_exclusion"]["reason"] == "stick broke"
    assert two["player"]["name"] == "Sam Okafor"
    assert check_store(store.data_dir).healthy
    # a stale assignment (a correction whose file write was lost) is found and rewritten
    side = sidecar_path(store.data_dir, shots[2].capture_file)
    doc = json.loads(side.read_text())
    doc["player"]["name"] = "Somebody Else"
    side.write_text(json.dumps(doc))
    report = check_store(store.data_dir)
    assert [f.kind for f in report.findings] == ["assignment"] and not report.healthy
    assert repair_store(store.data_dir).healthy
    assert read_sidecar(side)["player"]["name"] == "Alex Tremblay"
    # a deleted shot takes its assignment with it
    assert main(["shot", "delete", str(shots[2].id), "--yes", "--data", str(store.data_dir)]) == 0
    assert not side.exists() and not (store.data_dir / shots[2].capture_file).exists()


def test_a_lost_shot_row_is_rebuilt_and_a_capture_without_assignment_is_never_called_healthy(store):
    _import(store, "s1_alex_wrist_near_0[12]*")
    exclude_shots(store, [2], "bad take")
    before = {s.id: s for s in list_shots(store)}
    with store.transaction() as conn:
        conn.execute("DELETE FROM shots")  # as if the shots table's pages were lost
    report = check_store(store.data_dir)
    assert not report.healthy and sum(f.kind == "orphan_capture" for f in report.findings) == 2
    fixed = repair_store(store.data_dir)
    assert fixed.healthy, fixed.findings
    after = {s.id: s for s in list_shots(store)}
    assert sorted(after) == sorted(before)
    for i, s in before.items():
        a = after[i]
        assert (a.player, a.session_id, a.target, a.shot_type, a.status, a.manual_exclusion, a.created_at) == \
            (s.player, s.session_id, s.target, s.shot_type, s.status, s.manual_exclusion, s.created_at)
        assert a.prediction["x_cm"] == pytest.approx(s.prediction["x_cm"], abs=1e-9)
    # an assignment removed: its capture cannot be rebuilt, and doctor says so, never "healthy"
    victim = after[1]
    sidecar_path(store.data_dir, victim.capture_file).unlink()
    with store.transaction() as conn:
        conn.execute("DELETE FROM shots WHERE id = 1")
    fixed = repair_store(store.data_dir)
    assert not fixed.healthy
    assert any("no assignment file" in n and victim.capture_file in n for n in fixed.notes)
    assert any(f.kind == "orphan_capture" and victim.capture_file in f.message for f in fixed.findings)


def test_a_deleted_database_is_rebuilt_from_the_captures_folder_with_equal_report_numbers(store, capsys):
    _import(store, "s1_alex_wrist_near_0[1234]*")
    _import(store, "s1_sam_wrist_near_0[12]*", player="Sam Okafor")
    exclude_shots(store, [3], "stick broke")
    data = store.data_dir
    store.close()

    def reports() -> list[dict]:
        out = []
        for player in ("Alex Tremblay", "Sam Okafor"):
            assert main(["report", "--player", player, "--no-pdf", "--json", "--data", str(data)]) == 0
            out.append(json.loads(capsys.readouterr().out))
        assert main(["report", "--summary", "--session", "1", "--no-pdf", "--json", "--data", str(data)]) == 0
        out.append(json.loads(capsys.readouterr().out))
        return out

    before = reports()
    for name in os.listdir(data):
        if name.startswith("puckapp.sqlite3"):
            os.unlink(data / name)
    assert main(["doctor", "--data", str(data)]) == 1
    assert "rebuilds it from the 6 assignment file(s)" in capsys.readouterr().out
    assert main(["doctor", "--repair", "--json", "--data", str(data)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["healthy"] and "rebuilt 6 shot(s) from the captures folder" in report["repaired"]
    assert reports() == before
    with open_store(data) as again:
        assert [s.manual_exclusion for s in list_shots(again) if s.id == 3] == ["stick broke"]


def test_an_unreadable_database_file_is_put_aside_and_rebuilt(store, capsys):
    _import(store, "s1_alex_wrist_near_0[12]*")
    data = store.data_dir
    store.close()
    db = data / "puckapp.sqlite3"
    raw = bytearray(db.read_bytes())
    db.write_bytes(bytes(raw[: len(raw) // 2]))  # truncated to half
    raw[0] ^= 0xFF
    assert main(["doctor", "--repair", "--data", str(data)]) == 0
    out = capsys.readouterr().out
    assert "healthy" in out.splitlines()[-1] and "rebuilt 2 shot(s)" in out
    assert any(n.startswith("puckapp.sqlite3.damaged-") for n in os.listdir(data))


# ------------------------------------------------------------------------------------- privacy

def test_a_new_data_directory_is_private_whatever_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        data = tmp_path / "fresh"
        with open_store(data) as s:
            add_player(s, "Alex Tremblay", "L")
            create_session(s, date="2026-11-14", reference_marker="REF",
                           targets=[TargetSpec("near", (2.0, 6.0, 0.76))])
            import_captures(s, sorted(DEMO.glob("s1_alex_wrist_near_01*")), session_id=1,
                            player="Alex Tremblay", shot_type="wrist", target="near")
    finally:
        os.umask(old)
    mode = lambda p: stat.S_IMODE(p.stat().st_mode)  # noqa: E731
    assert mode(data) == 0o700 and mode(data / "captures") == 0o700
    assert mode(data / "puckapp.sqlite3") == 0o600
    files = list((data / "captures").iterdir())
    assert len(files) == 2 and all(mode(f) == 0o600 for f in files)  # the capture and its assignment
    assert check_store(data).findings == ()
    os.chmod(data, 0o755)
    report = check_store(data)
    assert [f.kind for f in report.findings] == ["privacy"] and report.healthy  # a warning, not damage
    assert "can be read by other accounts" in report.findings[0].message
    repair_store(data)
    assert mode(data) == 0o700


# --------------------------------------------------------------------------------- watch / doctor

def test_watch_never_leaves_a_partial_shot_beside_a_completed_duplicate(store, tmp_path):
    src = DEMO / "s1_alex_wrist_near_03.csv"
    _import(store, "s1_alex_wrist_near_03.csv")  # the complete capture, imported earlier
    folder = tmp_path / "in"
    folder.mkdir()
    f = folder / "take.csv"
    lines = src.read_bytes().splitlines(keepends=True)
    f.write_bytes(b"".join(lines[: len(lines) // 2]))  # the exporter wrote half
    clock = Clock()
    w = FolderWatcher(folder, settle_s=0.1, clock=clock)
    (p,) = settled(w, clock)
    first = import_watched(store, p, ALEX, entry=w.entry(p), clock=clock)
    assert first.status in ("ok", "excluded") and first.shot_id == 2
    w.handled(p, w.entry(p).sig, first)
    assert len(list_shots(store)) == 2
    report = check_store(store.data_dir)
    assert any(f.kind == "partial_capture" and f.shot_id == 2 for f in report.findings)  # doctor sees it
    f.write_bytes(src.read_bytes())  # ... and finished: the same bytes as shot 1
    (p,) = settled(w, clock)
    second = import_watched(store, p, ALEX, entry=w.entry(p), clock=clock)
    assert (second.status, second.shot_id, second.replaced) == ("duplicate", 1, 2)
    assert "removed shot 2" in second.message
    assert [s.id for s in list_shots(store)] == [1]
    assert check_store(store.data_dir).healthy


def test_import_json_prints_each_line_as_its_shot_is_committed(store, capsys, monkeypatch):
    from puckapp.capture import analyze as analyze_mod

    data = store.data_dir
    store.close()
    real = analyze_mod.analyze_capture
    seen_before: list[list[str]] = []

    def spy(path, *a, **kw):
        seen_before.append(capsys.readouterr().out.splitlines())  # printed before this file is analysed
        return real(path, *a, **kw)

    monkeypatch.setattr(analyze_mod, "analyze_capture", spy)
    files = sorted(str(p) for p in DEMO.glob("s1_alex_wrist_near_0[12]*"))
    rc = main(["import", *files, "--session", "1", "--player", "Alex Tremblay", "--shot-type", "wrist",
               "--target", "near", "--json", "--data", str(data)])
    last = capsys.readouterr().out.splitlines()
    assert rc == 0 and seen_before[0] == [] and len(seen_before[1]) == 1 and len(last) == 1
    assert json.loads(seen_before[1][0])["shot_id"] == 1 and json.loads(last[0])["shot_id"] == 2
