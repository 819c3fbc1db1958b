"""A damaged store is refused for writing, a poisoned row stays local, doctor finds and repairs damage,
read-only commands work on a read-only data directory, and names are safe (issue 13)."""

from __future__ import annotations

import ctypes
import json
import os
import sqlite3
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from puckapp.cli.main import main
from puckapp.errors import PuckappError, PuckappWarning
from puckapp.store import add_player, get_shot, list_players, list_shots, open_store
from puckapp.store.doctor import check_store, repair_store
from puckapp.store.schema import V1, V2

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "sessions" / "demo"
MANIFEST = json.loads((DEMO / "manifest.json").read_text())


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def demo_store(tmp_path_factory) -> Path:
    """Two players with eight shots each (both formats' worth), imported once for the module."""
    d = tmp_path_factory.mktemp("demo") / "data"
    assert main(["player", "add", "Alex Tremblay", "--hand", "L", "--data", str(d)]) == 0
    assert main(["player", "add", "Sam Okafor", "--hand", "R", "--data", str(d)]) == 0
    assert main(["session", "new", "--date", "2026-11-14", "--reference-marker", "REF",
                 "--target", "near:2,6,0.76", "--target", "far:2,13.5,0.76", "--data", str(d)]) == 0
    shots = MANIFEST["sessions"][0]["shots"]
    for player in ("Alex Tremblay", "Sam Okafor"):
        files = [str(DEMO / s["file"]) for s in shots if s["player"] == player and s["shot_type"] == "wrist"
                 and s["target"] == "near"][:8]
        assert main(["import", *files, "--session", "1", "--player", player, "--shot-type", "wrist",
                     "--target", "near", "--data", str(d)]) == 0
    return d


@pytest.fixture()
def store_copy(demo_store, tmp_path) -> Path:
    import shutil

    d = tmp_path / "data"
    shutil.copytree(demo_store, d)
    return d


def _damage_json(data: Path, shot_id: int, column: str = "launch_json") -> None:
    conn = sqlite3.connect(data / "puckapp.sqlite3")
    text = conn.execute(f"SELECT {column} FROM shots WHERE id = ?", (shot_id,)).fetchone()[0]
    conn.execute(f"UPDATE shots SET {column} = ? WHERE id = ?", ("{" + text[2:], shot_id))  # one byte gone
    conn.commit()
    conn.close()


def _reports(capsys, data: Path, player: str) -> tuple[int, str, str]:
    return run(capsys, "report", "--player", player, "--no-pdf", "--json", "--data", data)


# ------------------------------------------------------------------------------- poisoned rows

def test_a_corrupted_row_leaves_the_other_players_reports_working(store_copy, capsys):
    rc, before_sam, _ = _reports(capsys, store_copy, "Sam Okafor")
    rc, before_alex, _ = _reports(capsys, store_copy, "Alex Tremblay")
    with open_store(store_copy) as store:
        victim = next(s for s in list_shots(store) if s.player == "Alex Tremblay")
    _damage_json(store_copy, victim.id)
    rc, out, err = _reports(capsys, store_copy, "Sam Okafor")
    # Untouched, no warning: not Sam's shot. Only the session's validated position accuracy pools
    # every player's measured shots of Sam's sessions, so Alex's lost shot leaves that pool.
    def own(text):
        return {k: v for k, v in json.loads(text).items() if k != "position_accuracy"}
    assert rc == 0 and err == "" and own(out) == own(before_sam)
    rc, out, err = _reports(capsys, store_copy, "Alex Tremblay")
    assert rc == 0 and json.loads(out)["n_shots"] == json.loads(before_alex)["n_shots"] - 1
    assert err.count("\n") == 1 and f"warning: shot {victim.id} ({victim.original_name}, player Alex Tremblay) " \
                                    f"is damaged: its stored launch_json is not valid JSON" in err
    with open_store(store_copy) as store:
        with pytest.warns(PuckappWarning, match=f"shot {victim.id} "):
            shots = list_shots(store)
        assert victim.id not in {s.id for s in shots} and len(shots) == 15
        with pytest.raises(PuckappError, match=f"shot {victim.id} .* is damaged"):
            get_shot(store, victim.id)
        assert [p.n_shots for p in list_players(store)] == [8, 8]


def test_doctor_finds_and_repairs_a_damaged_row(store_copy, capsys):
    with open_store(store_copy) as store:
        victim = [s for s in list_shots(store) if s.status == "ok"][2]
    _damage_json(store_copy, victim.id, "prediction_json")
    _damage_json(store_copy, victim.id, "model_options_json")
    rc, out, err = run(capsys, "doctor", "--data", store_copy)
    assert rc == 1 and err == ""
    assert f"problem  shot {victim.id} ({victim.original_name}): stored prediction_json is not valid JSON" in out
    assert "[repairable: puckapp doctor --repair]" in out
    rc, out, err = run(capsys, "doctor", "--repair", "--json", "--data", store_copy)
    report = json.loads(out)
    assert rc == 0 and report["healthy"] and err == ""
    assert any(r.startswith(f"shot {victim.id} ") and "re-analysed from its stored capture" in r
               for r in report["repaired"])
    with open_store(store_copy) as store:
        again = get_shot(store, victim.id)
    assert again.status == victim.status
    assert again.prediction["x_cm"] == pytest.approx(victim.prediction["x_cm"], abs=1e-6)
    assert again.launch["speed_mps"] == pytest.approx(victim.launch["speed_mps"], abs=1e-9)


def _break_pages(db: Path, pages: range) -> None:
    raw = bytearray(db.read_bytes())
    size = int.from_bytes(raw[16:18], "big")
    for pg in pages:
        raw[(pg - 1) * size:(pg - 1) * size + 8] = b"\x0d\xff\xff\xff\xff\xff\xff\xff"
    db.write_bytes(bytes(raw))


def test_a_structurally_damaged_database_is_refused_for_writing_and_salvaged(store_copy, capsys):
    db = store_copy / "puckapp.sqlite3"
    conn = sqlite3.connect(db)
    conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    n_pages = conn.execute("PRAGMA page_count").fetchone()[0]
    conn.close()
    _break_pages(db, range(n_pages - 3, n_pages - 1))
    rc, out, err = run(capsys, "player", "add", "New", "--hand", "L", "--data", store_copy)
    assert rc == 2 and out == ""
    assert err.startswith(f"puckapp: error: database {db} is damaged (") and "puckapp will not write to it" in err
    assert f"puckapp doctor --data {store_copy}" in err and err.count("\n") == 1
    rc, out, err = run(capsys, "player", "list", "--data", store_copy)  # reading: a warning, then the list
    assert "warning: database" in err and "is damaged" in err
    rc, out, err = run(capsys, "doctor", "--data", store_copy)
    assert rc == 1 and "integrity_check" in out and "problem" in out
    rc, out, err = run(capsys, "doctor", "--repair", "--data", store_copy)
    assert rc == 0 and "salvaged the damaged database into a new one" in out and out.strip().endswith("healthy")
    assert list(store_copy.glob("puckapp.sqlite3.damaged-*"))  # the damaged file is kept
    rc, out, err = run(capsys, "player", "add", "New", "--hand", "L", "--data", store_copy)
    assert rc == 0 and err == ""


def test_zero_length_or_missing_database_beside_captures_is_an_error(store_copy, capsys):
    db = store_copy / "puckapp.sqlite3"
    for sidecar in ("-wal", "-shm"):
        Path(f"{db}{sidecar}").unlink(missing_ok=True)
    db.write_bytes(b"")
    for argv in (("player", "list"), ("session", "list"), ("player", "add", "X", "--hand", "L")):
        rc, out, err = run(capsys, *argv, "--data", store_copy)
        assert rc == 2 and out == "" and err.count("\n") == 1
        assert "is empty (0 bytes) but" in err and "holds 16 capture file(s)" in err
    db.unlink()
    rc, out, err = run(capsys, "session", "list", "--data", store_copy)
    assert rc == 2 and "is missing but" in err
    assert db.exists() is False  # nothing was created
    empty = store_copy.parent / "fresh"
    empty.mkdir()
    (empty / "puckapp.sqlite3").write_bytes(b"")  # no captures: simply a new store
    with open_store(empty) as store:
        assert list_players(store) == []


def test_doctor_reports_missing_and_changed_captures(store_copy, capsys):
    with open_store(store_copy) as store:
        a, b = list_shots(store)[:2]
    (store_copy / a.capture_file).unlink()
    with open(store_copy / b.capture_file, "ab") as f:
        f.write(b"\n")
    report = check_store(store_copy)
    kinds = {(f.kind, f.shot_id) for f in report.findings}
    assert ("capture_missing", a.id) in kinds and ("capture_changed", b.id) in kinds
    assert not report.healthy
    after = repair_store(store_copy)
    assert not after.healthy  # such damage is reported, not "repaired" away


# --------------------------------------------------------------------------------- read-only use

RO_WORKER = r"""
import os, sys
sys.path.insert(0, {repo!r})
target = sys.argv[1]
try:
    open(os.path.join(target, "probe"), "w").close()
    print("NOT_ENFORCED")
    sys.exit(0)
except PermissionError:
    pass
import puckapp.cli.main as m
sys.exit(m.main(sys.argv[2:] + ["--data", target]))
"""


def _drop_dac_override() -> None:
    """In the child: root without CAP_DAC_OVERRIDE/READ_SEARCH obeys file modes."""
    if os.geteuid() != 0:
        return
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):
        libc.prctl(24, cap, 0, 0, 0)  # PR_CAPBSET_DROP


def _run_ro(tmp_path: Path, data: Path, *argv: str) -> subprocess.CompletedProcess[str]:
    script = tmp_path / "ro_worker.py"
    script.write_text(RO_WORKER.format(repo=str(ROOT)))
    return subprocess.run([sys.executable, "-B", str(script), str(data), *argv], capture_output=True, text=True,
                          timeout=120, preexec_fn=_drop_dac_override)


def _read_only_tree(path: Path, mode_dirs: int, mode_files: int) -> None:
    for p in [path, *path.rglob("*")]:
        p.chmod(mode_dirs if p.is_dir() else mode_files)


def test_read_only_commands_work_on_a_read_only_data_dir(store_copy, tmp_path, capsys):
    rc, expected, _ = _reports(capsys, store_copy, "Sam Okafor")
    conn = sqlite3.connect(store_copy / "puckapp.sqlite3")
    conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    conn.close()
    for sidecar in ("-wal", "-shm"):
        Path(f"{store_copy / 'puckapp.sqlite3'}{sidecar}").unlink(missing_ok=True)
    _read_only_tree(store_copy, 0o555, 0o444)
    try:
        res = _run_ro(tmp_path, store_copy, "player", "list")
        if res.stdout.strip() == "NOT_ENFORCED":
            pytest.skip("cannot make a directory read-only for this user")
        assert res.returncode == 0 and res.stderr == "", res.stderr
        assert "Alex Tremblay" in res.stdout and "Sam Okafor" in res.stdout
        res = _run_ro(tmp_path, store_copy, "session", "list", "--json")
        assert res.returncode == 0 and json.loads(res.stdout)[0]["n_shots"] == 16, res.stderr
        res = _run_ro(tmp_path, store_copy, "report", "--player", "Sam Okafor", "--no-pdf", "--json")
        assert res.returncode == 0 and json.loads(res.stdout) == json.loads(expected), res.stderr
        res = _run_ro(tmp_path, store_copy, "doctor")
        assert res.returncode == 0 and "healthy" in res.stdout, res.stdout + res.stderr
        res = _run_ro(tmp_path, store_copy, "player", "add", "X", "--hand", "L")
        assert res.returncode == 2 and "not writable" in res.stderr
    finally:
        _read_only_tree(store_copy, 0o755, 0o644)


def test_a_read_only_store_of_an_older_schema_is_read_through_an_in_memory_upgrade(tmp_path):
    d = tmp_path / "old"
    d.mkdir()
    conn = sqlite3.connect(d / "puckapp.sqlite3")
    for sql in (*V1, *V2):
        conn.execute(sql)
    conn.execute("INSERT INTO players (name, hand, notes, created_at) VALUES ('Émile', 'L', '', 'x')")
    conn.execute("PRAGMA user_version = 2")
    conn.commit()
    conn.close()
    _read_only_tree(d, 0o555, 0o444)
    try:
        res = _run_ro(tmp_path, d, "player", "list", "--json")
        if res.stdout.strip() == "NOT_ENFORCED":
            pytest.skip("cannot make a directory read-only for this user")
        assert res.returncode == 0 and [p["name"] for p in json.loads(res.stdout)] == ["Émile"], res.stderr
    finally:
        _read_only_tree(d, 0o755, 0o644)
    conn = sqlite3.connect(d / "puckapp.sqlite3")
    assert conn.execute("PRAGMA user_version").fetchone()[0] == 2  # nothing was written
    conn.close()


# ------------------------------------------------------------------------------------------ names

def test_player_names_are_unique_under_unicode_casefold_and_nfc(tmp_path):
    with open_store(tmp_path / "d") as store:
        add_player(store, "émile", "L")
        for other in ("ÉMILE", "E\u0301mile", "E\u0301MILE"):
            with pytest.raises(PuckappError, match="a player named 'émile' already exists"):
                add_player(store, other, "R")
        add_player(store, "Straße", "R")
        with pytest.raises(PuckappError, match="already exists"):
            add_player(store, "STRASSE", "R")
        from puckapp.store import get_player

        assert get_player(store, "E\u0301MILE").name == "émile"
        assert len(list_players(store)) == 2


def test_existing_names_that_collide_are_kept_and_reported_by_doctor(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    conn = sqlite3.connect(d / "puckapp.sqlite3")
    for sql in (*V1, *V2):
        conn.execute(sql)
    for name in ("ÉMILE", "émile"):  # accepted by the v2 schema (NOCASE folds ASCII only)
        conn.execute("INSERT INTO players (name, hand, notes, created_at) VALUES (?, 'L', '', 'x')", (name,))
    conn.execute("PRAGMA user_version = 2")
    conn.commit()
    conn.close()
    with open_store(d) as store:  # migrates to v3
        assert sorted(p.name for p in list_players(store)) == ["ÉMILE", "émile"]
    clashes = [f for f in check_store(d).findings if f.kind == "name_clash"]
    assert len(clashes) == 1 and "émile" in clashes[0].message


@pytest.mark.parametrize("argv, what", [
    (("player", "add", "\x1b[31mRed", "--hand", "L"), "player name must not contain control characters"),
    (("player", "add", "Ok", "--hand", "L", "--notes", "bell\x07"), "notes must not contain control characters"),
    (("session", "new", "--date", "2026-01-01", "--target", "a:0,1,0", "--facility", "Rink\x1b[2J"),
     "facility must not contain control characters"),
    (("session", "new", "--date", "2026-01-01", "--target", "a:0,1,0", "--notes", "a\u202eb"),
     "notes must not contain control characters"),
])
def test_control_characters_are_refused_at_input(tmp_path, capsys, argv, what):
    rc, out, err = run(capsys, *argv, "--data", tmp_path / "d")
    assert rc == 2 and what in err and "\x1b" not in err and "\x07" not in err and err.count("\n") == 1


def test_player_list_never_sends_ansi_escapes_to_the_terminal(tmp_path, capsys):
    d = tmp_path / "d"
    with open_store(d) as store:
        add_player(store, "Plain", "L")
    conn = sqlite3.connect(d / "puckapp.sqlite3")  # a name stored by an older puckapp
    conn.execute("INSERT INTO players (name, hand, notes, created_at, name_key) VALUES (?, 'R', ?, 'x', 'k')",
                 ("\x1b[31mRed\x1b[0m", "note\x1b]0;title\x07"))
    conn.commit()
    conn.close()
    rc, out, err = run(capsys, "player", "list", "--data", d)
    assert rc == 0 and "\x1b" not in out and "\x07" not in out
    assert "\\x1b[31mRed\\x1b[0m" in out


def test_a_data_dir_path_too_long_for_sqlite_is_one_line_naming_the_limit(tmp_path, capsys):
    d = tmp_path.joinpath(*(["e" * 200] * 3))
    rc, out, err = run(capsys, "player", "add", "A", "--hand", "L", "--data", d)
    assert rc == 2 and err.count("\n") == 1 and "SQLite opens at most 503" in err
    rc, out, err = run(capsys, "player", "list", "--data", d)
    assert rc == 2 and "SQLite opens at most 503" in err


def test_no_library_warning_reaches_stderr(tmp_path, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # would turn any warning the CLI lets through into a failure
        rc, out, err = run(capsys, "player", "list", "--data", tmp_path / "none")
    assert rc == 0 and err == ""


# ------------------------------------------------------------------------- issue 22: lost shots

def _invert(db: Path, page: int, n: int = 16, at: int = 0) -> None:
    raw = bytearray(db.read_bytes())
    size = int.from_bytes(raw[16:18], "big")
    for i in range(n):
        raw[(page - 1) * size + at + i] ^= 0xFF
    db.write_bytes(bytes(raw))


def _table_rows(data: Path) -> list[tuple]:
    conn = sqlite3.connect(data / "puckapp.sqlite3")
    try:
        return conn.execute(
            "SELECT s.id, p.name, p.hand, x.id, x.date, x.reference_marker, t.name, t.dx, t.dy, t.dz, t.diameter_m,"
            " s.shot_type, s.status, s.manual_exclusion, s.created_at FROM shots s JOIN players p ON p.id = s.player_id"
            " JOIN sessions x ON x.id = s.session_id JOIN targets t ON t.id = s.target_id ORDER BY s.id").fetchall()
    finally:
        conn.close()


def test_with_the_shots_root_page_damaged_repair_restores_every_shot_from_the_captures(store_copy, capsys):
    with open_store(store_copy) as store:
        from puckapp.store import exclude_shots

        exclude_shots(store, [2, 9], "stick broke")
    before = _table_rows(store_copy)
    rc, reports_before, _ = _reports(capsys, store_copy, "Alex Tremblay")
    conn = sqlite3.connect(store_copy / "puckapp.sqlite3")
    conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    root = conn.execute("SELECT rootpage FROM sqlite_master WHERE name = 'shots'").fetchone()[0]
    conn.close()
    _invert(store_copy / "puckapp.sqlite3", root)
    rc, out, err = run(capsys, "doctor", "--data", store_copy)
    assert rc == 1 and "healthy" not in out.splitlines()[-1]
    rc, out, err = run(capsys, "doctor", "--repair", "--json", "--data", store_copy)
    report = json.loads(out)
    assert rc == 0 and report["healthy"], out
    assert "rebuilt 16 shot(s) from the captures folder" in report["repaired"]
    assert _table_rows(store_copy) == before  # players, sessions, types, targets, staff exclusions
    rc, reports_after, _ = _reports(capsys, store_copy, "Alex Tremblay")
    assert json.loads(reports_after) == json.loads(reports_before)


def test_a_row_sqlite_cannot_decode_is_left_out_of_shot_list_and_export(store_copy, capsys, tmp_path):
    conn = sqlite3.connect(store_copy / "puckapp.sqlite3")
    conn.execute("UPDATE shots SET extra_json = CAST(X'7B22FF22' AS TEXT) WHERE id = 4")  # not UTF-8
    conn.commit()
    conn.close()
    rc, out, err = run(capsys, "shot", "list", "--session", "1", "--data", store_copy)
    assert rc == 0 and err.count("\n") == 1 and "shot 4 is damaged" in err
    assert len(out.splitlines()) == 1 + 15
    rc, out, err = run(capsys, "export", "--all", "--format", "json", "--out", tmp_path / "x.json",
                       "--data", store_copy)
    assert rc == 0 and "shot 4" in err
    assert len(json.loads((tmp_path / "x.json").read_text())) == 15


@pytest.mark.parametrize("value", ["1e308", "-1e308", "1" + "0" * 400, '"abc"', "null", "true", "[[[[1]]]]"])
def test_one_shots_extreme_stored_prediction_leaves_every_other_shot_and_player_reported(store_copy, capsys,
                                                                                          tmp_path, value):
    from puckapp.tui.core import impact_cm, radial_cm

    rc, sam_before, _ = _reports(capsys, store_copy, "Sam Okafor")
    rc, alex_before, _ = _reports(capsys, store_copy, "Alex Tremblay")
    with open_store(store_copy) as store:
        victim = next(s for s in list_shots(store) if s.player == "Alex Tremblay" and s.status == "ok")
    conn = sqlite3.connect(store_copy / "puckapp.sqlite3")
    text = conn.execute("SELECT prediction_json FROM shots WHERE id = ?", (victim.id,)).fetchone()[0]
    pred = json.loads(text)
    new = json.dumps({**pred, "x_cm": "@X@", "radial_cm": "@X@", "sigma_x_cm": "@X@"}).replace('"@X@"', value)
    conn.execute("UPDATE shots SET prediction_json = ? WHERE id = ?", (new, victim.id))
    conn.commit()
    conn.close()
    rc, out, err = _reports(capsys, store_copy, "Sam Okafor")
    own = ("n_shots", "cells", "n_excluded")  # Sam's own numbers (the pooled comparison includes Alex's shots)
    assert rc == 0 and {k: json.loads(out).get(k) for k in own} == {k: json.loads(sam_before).get(k) for k in own}
    rc, out, err = _reports(capsys, store_copy, "Alex Tremblay")
    assert rc == 0 and json.loads(out)["n_shots"] == json.loads(alex_before)["n_shots"] - 1
    assert err.count("\n") >= 1 and f"shot {victim.id} " in err and "unexpected" not in err
    for argv in (["report", "--player", "Alex Tremblay", "--staff", "--out", tmp_path / "r"],
                 ["report", "--player", "Sam Okafor", "--staff", "--out", tmp_path / "r"],
                 ["report", "--summary", "--session", "1", "--json", "--out", tmp_path / "r"],
                 ["export", "--all", "--format", "json", "--out", tmp_path / "x.json"],
                 ["export", "--all", "--format", "csv", "--out", tmp_path / "x.csv"],
                 ["shot", "list", "--session", "1", "--json"]):
        (tmp_path / "r").mkdir(exist_ok=True)
        rc, out, err = run(capsys, *argv, "--data", store_copy)
        assert rc == 0 and "unexpected" not in err, (argv, err)
        for line in out.splitlines():
            if line.startswith(("{", "[")):
                json.loads(line, parse_constant=lambda c: pytest.fail(f"{c} in JSON output"))
    json.loads((tmp_path / "x.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    with open_store(store_copy) as store:
        for s in list_shots(store):  # the TUI's table cells: a number or None, never an exception
            xz, r = impact_cm(s), radial_cm(s)
            assert xz is None or all(abs(v) < float("inf") for v in xz)
            assert r is None or abs(r) < float("inf")
