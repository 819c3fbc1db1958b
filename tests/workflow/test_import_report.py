"""Import, re-run and report through the CLI on the shipped demo captures; bad input on the way."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pytest

from puckapp.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "sessions" / "demo"
MANIFEST = json.loads((DEMO / "manifest.json").read_text())


def shots_of(player, kind, target, session=0):
    return [str(DEMO / s["file"]) for s in MANIFEST["sessions"][session]["shots"]
            if s["player"] == player and s["shot_type"] == kind and s["target"] == target]


@pytest.fixture()
def data(tmp_path, capsys):
    d = tmp_path / "data"
    assert main(["player", "add", "Alex Tremblay", "--hand", "L", "--data", str(d)]) == 0
    assert main(["player", "add", "Sam Okafor", "--hand", "R", "--data", str(d)]) == 0
    assert main(["session", "new", "--date", "2026-11-14", "--temperature", "0.4", "--humidity", "41",
                 "--pressure", "101200", "--reference-marker", "REF", "--target", "near:2,6,0.76",
                 "--target", "far:2,13.5,0.76", "--json", "--data", str(d)]) == 0
    sid = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["id"]
    return d, sid


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_import_then_report_json(data, capsys, tmp_path):
    d, sid = data
    files = shots_of("Alex Tremblay", "wrist", "near")[:6]
    code, out, err = run(capsys, "import", *files, "--session", str(sid), "--player", "Alex Tremblay",
                         "--shot-type", "wrist", "--target", "near", "--json", "--data", str(d))
    assert code == 0, err
    rows = [json.loads(l) for l in out.splitlines()]
    assert len(rows) == 6 and all(r["status"] in ("ok", "excluded") for r in rows)
    ok = [r for r in rows if r["status"] == "ok"]
    assert ok and all(abs(r["result"]["impact"]["x_cm"]) < 150 for r in ok)
    code, out, _ = run(capsys, "report", "--player", "Alex Tremblay", "--session", str(sid), "--json",
                       "--out", str(tmp_path / "r.pdf"), "--data", str(d))
    rep = json.loads(out)
    assert code == 0 and Path(rep["pdf"]).stat().st_size > 10_000
    cell = rep["cells"][0]
    assert set(cell) >= {"shot_type", "target", "n", "mean_lr_cm", "mean_vertical_cm", "mean_radial_cm",
                         "grouping_cm", "mean_speed_mps", "on_target_pct", "quadrants"}
    assert cell["shot_type"] == "wrist" and cell["target"] == "near" and cell["n"] == len(ok)
    # --no-pdf: the metrics alone
    code, out, _ = run(capsys, "report", "--player", "Alex Tremblay", "--no-pdf", "--json", "--data", str(d))
    assert json.loads(out)["pdf"] is None and json.loads(out)["cells"][0]["n"] == len(ok)


def test_duplicate_and_bad_file_among_good_ones(data, capsys, tmp_path):
    d, sid = data
    good = shots_of("Sam Okafor", "slap", "far")[:3]
    bad = tmp_path / "broken.csv"
    bad.write_text("Trajectories\n240\n,,a:b\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n1,0,1,2\n")
    code, out, err = run(capsys, "import", good[0], str(bad), good[1], good[0], "--session", str(sid),
                         "--player", "Sam Okafor", "--shot-type", "slap", "--target", "far", "--data", str(d))
    assert code == 2
    errors = [l for l in err.splitlines() if l.strip()]
    assert len(errors) == 2 and str(bad) in errors[0] and "already imported" in errors[1]
    assert "4 file(s): " in out and "2 not imported" in out
    code, out, _ = run(capsys, "player", "list", "--json", "--data", str(d))
    sam = [p for p in json.loads(out) if p["name"] == "Sam Okafor"][0]
    assert sam["n_shots"] == 2


@pytest.mark.parametrize("change,needle", [
    (["--player", "Nobody"], "no player named 'Nobody'"),
    (["--session", "99"], "no session 99"),
    (["--target", "mid"], "has no target 'mid'"),
])
def test_unknown_player_session_target(data, capsys, change, needle):
    d, sid = data
    argv = {"--player": "Alex Tremblay", "--session": str(sid), "--target": "near"}
    argv[change[0]] = change[1]
    flat = [x for kv in argv.items() for x in kv]
    code, out, err = run(capsys, "import", shots_of("Alex Tremblay", "wrist", "near")[0], *flat,
                         "--shot-type", "wrist", "--data", str(d))
    assert code == 2 and needle in err and err.count("\n") == 1
    con = sqlite3.connect(d / "puckapp.sqlite3")
    assert con.execute("select count(*) from shots").fetchone()[0] == 0


def test_rerun_with_magnus_moves_left_handed_shots_left(data, capsys):
    d, sid = data
    files = shots_of("Alex Tremblay", "wrist", "near")[:5]
    run(capsys, "import", *files, "--session", str(sid), "--player", "Alex Tremblay", "--shot-type", "wrist",
        "--target", "near", "--data", str(d))
    _, before, _ = run(capsys, "report", "--player", "Alex Tremblay", "--no-pdf", "--json", "--data", str(d))
    code, out, _ = run(capsys, "rerun", "--magnus", "--json", "--data", str(d))
    assert code == 0 and json.loads(out)["updated"] >= 3
    _, after, _ = run(capsys, "report", "--player", "Alex Tremblay", "--no-pdf", "--json", "--data", str(d))
    lr_before = json.loads(before)["cells"][0]["mean_lr_cm"]
    lr_after = json.loads(after)["cells"][0]["mean_lr_cm"]
    assert -3.0 < lr_after - lr_before < -0.5  # Magnus pushes a left-handed shot left, ~1.6 cm at 7.5 m


def test_report_for_a_player_without_shots_is_a_clean_error(data, capsys):
    d, sid = data
    code, _, err = run(capsys, "report", "--player", "Sam Okafor", "--data", str(d))
    assert code == 2 and "no analysed shots" in err


def test_missing_data_directory_for_report(tmp_path, capsys):
    code, _, err = run(capsys, "report", "--player", "X", "--data", str(tmp_path / "nope"))
    assert code == 2 and err.count("\n") == 1


def test_demo_end_to_end(tmp_path, capsys):
    out = tmp_path / "demo.pdf"
    code, text, err = run(capsys, "demo", "--out", str(out), "--json")
    summary = json.loads(text)
    assert code == 0, err
    assert summary["outcomes"]["error"] == 0 and summary["outcomes"]["ok"] >= 140
    assert 1 <= summary["outcomes"]["excluded"] <= 12
    assert out.exists() and len(summary["reports"]) == 2
    left = summary["reports"]["Alex Tremblay"]["cells"]
    assert {c["target"] for c in left} == {"near", "far"} and {c["shot_type"] for c in left} == {"wrist", "slap"}


def test_reference_marker_position_from_sample_and_from_stored_shots(data, capsys):
    from puckapp.store import open_store
    from puckapp.store.importer import peek_markers, session_reference_position

    d, sid = data
    sample = shots_of("Alex Tremblay", "wrist", "near")[0]
    markers = peek_markers(sample)
    assert markers[0].label == "REF" and markers[0].motion_mm < 5
    assert markers[0].position_m == pytest.approx((-2.0, 1.5, 0.0), abs=0.002)
    with open_store(d) as store:
        assert session_reference_position(store, sid) is None
    run(capsys, "import", sample, "--session", str(sid), "--player", "Alex Tremblay", "--shot-type", "wrist",
        "--target", "near", "--data", str(d))
    with open_store(d) as store:
        assert session_reference_position(store, sid) == pytest.approx((-2.0, 1.5, 0.0), abs=0.002)


def test_a_folder_without_captures_is_an_error(data, capsys, tmp_path):
    d, sid = data
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("nothing here")
    code, _, err = run(capsys, "import", str(empty), "--session", str(sid), "--player", "Alex Tremblay",
                       "--shot-type", "wrist", "--target", "near", "--data", str(d))
    assert code == 2 and "holds no capture files" in err and err.count("\n") == 1
