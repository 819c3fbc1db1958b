"""`puckapp player ...` / `puckapp session ...` through puckapp.cli.main.main, text and --json output."""

from __future__ import annotations

import ast
import json
import sqlite3
from pathlib import Path

import pytest

import puckapp.cli.main as cli_main
from puckapp.cli import store_cmds
from puckapp.store import add_shot, open_store


@pytest.fixture(autouse=True)
def only_store_commands(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    # Isolate from command modules other people are still writing; the store's own module is real.
    monkeypatch.setattr(cli_main, "COMMAND_MODULES", ("puckapp.cli.store_cmds",))
    monkeypatch.delenv("PUCKAPP_DATA", raising=False)
    monkeypatch.setattr("puckapp.store.db.default_data_dir", lambda: tmp_path / "platform" / "puckapp")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        rc = cli_main.main(list(argv))
    except SystemExit as exc:  # argparse errors
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return rc, out, err


def test_store_cmds_is_registered() -> None:
    # Read the tuple from the source: the autouse fixture has replaced the module attribute.
    tree = ast.parse(Path(cli_main.__file__).read_text())
    (node,) = [n for n in ast.walk(tree) if isinstance(n, ast.AnnAssign) and getattr(n.target, "id", "") == "COMMAND_MODULES"]
    assert "puckapp.cli.store_cmds" in ast.literal_eval(node.value)


def test_player_add_list_edit_delete(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d = str(tmp_path / "d")
    rc, out, _ = run(capsys, "player", "add", "Ann", "--hand", "L", "--notes", "captain", "--data", d, "--json")
    assert rc == 0 and json.loads(out) == {"id": 1, "name": "Ann", "hand": "L", "notes": "captain", "n_shots": 0}
    rc, out, _ = run(capsys, "player", "add", "Ben", "--hand", "r", "--data", d)
    assert rc == 0 and "added player Ben (R), id 2" in out
    rc, out, _ = run(capsys, "player", "list", "--json", "--data", d)
    assert [(p["name"], p["hand"], p["n_shots"]) for p in json.loads(out)] == [("Ann", "L", 0), ("Ben", "R", 0)]
    assert set(json.loads(out)[0]) == {"id", "name", "hand", "notes", "n_shots"}
    rc, out, _ = run(capsys, "player", "list", "--data", d)
    assert rc == 0 and "captain" in out and out.splitlines()[0].split() == ["ID", "NAME", "HAND", "SHOTS", "NOTES"]
    rc, out, _ = run(capsys, "player", "edit", "ben", "--name", "Benny", "--hand", "L", "--notes", "new", "--data", d)
    assert rc == 0 and "Benny (L)" in out
    rc, out, _ = run(capsys, "player", "delete", "Benny", "--data", d)
    assert rc == 0 and "deleted player Benny" in out
    rc, out, _ = run(capsys, "player", "list", "--json", "--data", d)
    assert [p["name"] for p in json.loads(out)] == ["Ann"]


def test_player_errors_are_one_line_exit_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d = str(tmp_path / "d")
    run(capsys, "player", "add", "Ann", "--hand", "L", "--data", d)
    cases = [
        (("player", "add", "X", "--hand", "Q"), "hand must be L or R"),
        (("player", "add", "ann", "--hand", "R"), "a player named 'Ann' already exists"),
        (("player", "edit", "Zed", "--hand", "L"), "no player named 'Zed'; known: Ann"),
        (("player", "edit", "Ann"), "nothing to change"),
        (("player", "delete", "Zed"), "no player named 'Zed'"),
    ]
    for argv, msg in cases:
        rc, out, err = run(capsys, *argv, "--data", d)
        assert rc == 2 and msg in err and err.startswith("puckapp: error: "), (argv, err)
        assert err.count("\n") == 1 and "Traceback" not in err


def test_player_delete_with_shots_needs_force(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d = tmp_path / "d"
    run(capsys, "player", "add", "Ann", "--hand", "L", "--data", str(d))
    run(capsys, "session", "new", "--date", "2024-01-31", "--target", "near:0,7.5,0", "--data", str(d))
    cap = tmp_path / "t.c3d"
    cap.write_bytes(b"c")
    with open_store(d) as store:
        add_shot(store, player="Ann", session_id=1, shot_type="wrist", target="near", capture_path=cap,
                 analysis={}, model_options={})
    rc, _, err = run(capsys, "player", "delete", "Ann", "--data", str(d))
    assert rc == 2 and "has 1 shot(s)" in err and "--force" in err
    rc, out, _ = run(capsys, "player", "list", "--json", "--data", str(d))
    assert json.loads(out)[0]["n_shots"] == 1
    rc, out, _ = run(capsys, "player", "delete", "Ann", "--force", "--data", str(d))
    assert rc == 0 and "and 1 shot(s)" in out


def test_session_new_list_show(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d = str(tmp_path / "d")
    rc, out, err = run(capsys, "session", "new", "--date", "2024-01-31", "--facility", "McConnell Arena",
                       "--temperature", "5", "--humidity", "60", "--pressure", "101000",
                       "--reference-marker", "REF", "--target", "near:2,7.5,0.76", "--target", "far:2,15,0.76",
                       "--target-diameter", "0.3", "--notes", "cold", "--json", "--data", d)
    assert rc == 0, err
    created = json.loads(out)
    assert created["id"] == 1 and created["reference_marker"] == "REF"
    from puckapp.physics.air import air_density

    assert created["air_density"] == pytest.approx(air_density(5, 60, 101000), rel=1e-12)
    assert [(t["name"], t["offset_m"], t["diameter_m"], t["height_m"]) for t in created["targets"]] == [
        ("near", [2.0, 7.5, 0.76], 0.3, 0.76), ("far", [2.0, 15.0, 0.76], 0.3, 0.76)]
    rc, out, _ = run(capsys, "session", "new", "--date", "2024-02-01", "--target", "near:0,7.5,0",
                     "--air-density", "1.3", "--json", "--data", d)
    assert json.loads(out)["air_density"] == 1.3 and json.loads(out)["temperature_c"] is None
    rc, out, _ = run(capsys, "session", "list", "--json", "--data", d)
    assert [s["id"] for s in json.loads(out)] == [2, 1]
    rc, out, _ = run(capsys, "session", "list", "--data", d)
    assert rc == 0 and "near,far" in out and "McConnell Arena" in out
    rc, out, _ = run(capsys, "session", "show", "1", "--json", "--data", d)
    assert json.loads(out)["facility"] == "McConnell Arena" and json.loads(out)["n_shots"] == 0
    rc, out, _ = run(capsys, "session", "show", "1", "--data", d)
    assert rc == 0 and "far: c = (+200.0, +1500.0, +76.0) cm, diameter 30.0 cm" in out
    rc, _, err = run(capsys, "session", "show", "7", "--data", d)
    assert rc == 2 and err == "puckapp: error: no session 7\n"


def test_session_new_without_physics_stores_null_density(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(store_cmds, "_density_fn", lambda: None)
    rc, out, err = run(capsys, "session", "new", "--date", "2024-01-31", "--temperature", "5", "--humidity", "50",
                       "--pressure", "100000", "--target", "near:0,7.5,0", "--json", "--data", str(tmp_path))
    assert rc == 0 and json.loads(out)["air_density"] is None and "air density not computed" in err


@pytest.mark.parametrize("extra,msg", [
    (["--date", "2024-13-01"], "ISO date"),
    (["--date", "yesterday"], "ISO date"),
    (["--target", "near:0,7.5"], "NAME:DX,DY,DZ"),
    (["--target", "near"], "NAME:DX,DY,DZ"),
    (["--temperature", "5", "--humidity", "50"], "missing: pressure"),
    (["--temperature", "5", "--humidity", "150", "--pressure", "100000"], "humidity must be between 0 and 100"),
    (["--temperature", "5", "--humidity", "50", "--pressure", "-3"], "pressure must be > 0"),
    (["--temperature", "warm", "--humidity", "50", "--pressure", "100000"], "argument --temperature: not a number"),
    (["--target-height", "0"], "must be > 0"),
])
def test_session_new_bad_values(capsys: pytest.CaptureFixture[str], tmp_path: Path, extra: list[str], msg: str) -> None:
    argv = ["session", "new", "--data", str(tmp_path / "d")]
    if "--date" not in extra:
        argv += ["--date", "2024-01-31"]
    if "--target" not in extra:
        argv += ["--target", "near:0,7.5,0"]
    rc, out, err = run(capsys, *argv, *extra)
    assert rc == 2 and msg in err and err.count("\n") == 1, err
    with open_store(tmp_path / "d", create=False) as store:
        assert store.conn.execute("SELECT count(*) FROM sessions").scalar() == 0


def test_session_new_requires_a_target(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, _, err = run(capsys, "session", "new", "--date", "2024-01-31", "--data", str(tmp_path))
    assert rc == 2 and "--target" in err


def test_data_dir_precedence_on_the_command_line(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    platform_db = tmp_path / "platform" / "puckapp" / "puckapp.sqlite3"
    run(capsys, "player", "add", "P", "--hand", "L")  # platform dir, parents created
    assert platform_db.is_file()
    monkeypatch.setenv("PUCKAPP_DATA", str(tmp_path / "env"))
    run(capsys, "player", "add", "E", "--hand", "L")
    run(capsys, "player", "add", "C", "--hand", "L", "--data", str(tmp_path / "cli"))
    for where, name in (("platform/puckapp", "P"), ("env", "E"), ("cli", "C")):
        conn = sqlite3.connect(tmp_path / where / "puckapp.sqlite3")
        assert [r[0] for r in conn.execute("SELECT name FROM players")] == [name]
        conn.close()


def test_read_commands_on_missing_dir_create_nothing(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d = tmp_path / "none"
    rc, out, _ = run(capsys, "player", "list", "--json", "--data", str(d))
    assert rc == 0 and json.loads(out) == []
    rc, out, _ = run(capsys, "session", "list", "--data", str(d))
    assert rc == 0 and "no sessions yet" in out
    rc, _, err = run(capsys, "session", "show", "1", "--data", str(d))
    assert rc == 2 and "no session 1" in err
    assert not d.exists()


def test_write_to_missing_dir_with_missing_parent(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d = tmp_path / "no" / "such"
    rc, _, err = run(capsys, "player", "add", "A", "--hand", "L", "--data", str(d))
    assert rc == 2 and f"data directory {d} does not exist" in err and not d.parent.exists()


def test_corrupt_database_from_the_cli(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    (tmp_path / "puckapp.sqlite3").write_bytes(b"\x00garbage" * 512)
    for argv in (("player", "list"), ("player", "add", "A", "--hand", "L")):
        rc, _, err = run(capsys, *argv, "--data", str(tmp_path))
        assert rc == 2 and "is corrupt or not a puckapp database" in err and err.count("\n") == 1
