"""`puckapp shot ...`, `puckapp session edit|delete|new --like`, `puckapp audit` and the global --data:
every command, and bad input (one line, exit 2, nothing changed)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from puckapp.cli.main import main

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo" / "captures"


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def js(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


@pytest.fixture
def d(tmp_path, capsys):
    """A data dir given before the subcommand: two players, two sessions, five of Alex's shots."""
    d = str(tmp_path / "data")
    for argv in (["player", "add", "Alex Tremblay", "--hand", "L"], ["player", "add", "Sam Okafor", "--hand", "R"],
                 ["session", "new", "--date", "2026-11-14", "--temperature", "0.4", "--humidity", "41",
                  "--pressure", "101200", "--reference-marker", "REF", "--target", "near:2,6,0.76",
                  "--target", "far:2,13.5,0.76"],
                 ["session", "new", "--date", "2026-11-21", "--target", "far:2,13.5,0.76"],
                 ["import", *map(str, sorted(DEMO.glob("s1_alex_wrist_near_0[1-5]*"))), "--session", "1",
                  "--player", "Alex Tremblay", "--shot-type", "wrist", "--target", "near"]):
        assert main(["--data", d, *argv]) == 0
    capsys.readouterr()
    return d


def everything(capsys, d):
    return (js(capsys, "shot", "list", "--session", "1", "--data", d),
            js(capsys, "shot", "list", "--session", "2", "--data", d),
            js(capsys, "session", "list", "--data", d), js(capsys, "audit", "--data", d, "--limit", "1000"))


def test_data_before_the_subcommand_runs_the_command(d, capsys):
    code, out, _ = run(capsys, "--data", d, "player", "list")
    assert code == 0 and "Alex Tremblay" in out and "Sam Okafor" in out
    code, out, _ = run(capsys, "--data", "/nonexistent/elsewhere", "player", "list", "--data", d)
    assert code == 0 and "Alex Tremblay" in out  # given after the command too, that one wins


def test_shot_list_and_show(d, capsys):
    shots = js(capsys, "shot", "list", "--session", "1", "--data", d)
    assert [s["id"] for s in shots] == [1, 2, 3, 4, 5]
    assert {"file", "status", "manual_exclusion", "excluded_by_staff", "batch_id"} <= set(shots[0]) | {"file"}
    excluded = js(capsys, "shot", "list", "--session", "1", "--status", "excluded", "--data", d)
    assert [s["status"] for s in excluded] == ["excluded"] and excluded[0]["exclusions"]
    assert js(capsys, "shot", "list", "--session", "1", "--player", "sam okafor", "--data", d) == []
    code, out, _ = run(capsys, "shot", "list", "--session", "1", "--data", d)
    head = out.splitlines()[0].split()
    assert code == 0 and head == ["ID", "PLAYER", "TYPE", "TARGET", "STATUS", "X_CM", "Z_CM", "R_CM", "FILE", "REASON"]
    assert "s1_alex_wrist_near_04.c3d" in out and "insufficient data" in out
    one = js(capsys, "shot", "show", "3", "--data", d)
    assert one["id"] == 3 and one["original_name"] == "s1_alex_wrist_near_03.csv" and one["batch_id"] == 1
    code, out, _ = run(capsys, "shot", "show", "3", "--data", d)
    assert code == 0 and out.startswith("shot 3: Alex Tremblay, wrist, target near, session 1")


def test_shot_move_exclude_include_delete_and_undo(d, capsys):
    moved = js(capsys, "shot", "move", "1", "2", "--player", "Sam Okafor", "--target", "far", "--data", d)
    assert moved["moved"] == [1, 2] and moved["reanalysed"] == 2
    assert {(s["player"], s["target"]) for s in moved["shots"]} == {("Sam Okafor", "far")}
    moved = js(capsys, "shot", "move", "3", "--session", "2", "--target", "far", "--shot-type", "slap", "--data", d)
    assert (moved["shots"][0]["session_id"], moved["shots"][0]["shot_type"]) == (2, "slap")

    ex = js(capsys, "shot", "exclude", "5", "--reason", "stick clipped the puck", "--data", d)
    assert ex == {"excluded": [5], "reason": "stick clipped the puck"}
    shot = js(capsys, "shot", "show", "5", "--data", d)
    assert (shot["status"], shot["manual_exclusion"], shot["excluded_by_staff"], shot["exclusions"]) == (
        "excluded", "stick clipped the puck", True, [])
    code, out, _ = run(capsys, "shot", "show", "5", "--data", d)
    assert "excluded by staff: stick clipped the puck" in out
    assert js(capsys, "shot", "include", "5", "--data", d) == {"included": [5], "status": {"5": "ok"}}

    code, _, err = run(capsys, "shot", "delete", "5", "--data", d)  # no terminal to ask: refused
    assert code == 2 and "add --yes" in err and err.count("\n") == 1
    assert js(capsys, "shot", "delete", "5", "--yes", "--data", d) == {"deleted": [5]}

    undone = js(capsys, "shot", "undo-import", "--yes", "--data", d)
    assert undone == {"batch": 1, "deleted": [1, 2, 3, 4]}
    assert js(capsys, "shot", "list", "--session", "1", "--data", d) == []
    code, _, err = run(capsys, "shot", "undo-import", "--yes", "--data", d)
    assert code == 2 and "no import to undo" in err

    actions = [e["action"] for e in js(capsys, "audit", "--data", d)]
    assert actions[:6] == ["import.undo", "shot.delete", "shot.include", "shot.exclude", "shot.move", "shot.move"]
    code, out, _ = run(capsys, "audit", "--shot", "5", "--data", d)
    assert code == 0 and "excluded shot 5 by staff: stick clipped the puck" in out


def test_delete_asks_in_a_terminal(d, capsys, monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True
    monkeypatch.setattr("sys.stdin", Tty("n\n"))
    monkeypatch.setattr("sys.stderr.isatty", lambda: True, raising=False)
    code, _, err = run(capsys, "shot", "delete", "1", "--data", d)
    assert code == 2 and "Delete shot(s) 1" in err and "cancelled: nothing changed" in err
    monkeypatch.setattr("sys.stdin", Tty("y\n"))
    code, out, _ = run(capsys, "shot", "delete", "1", "--data", d)
    assert code == 0 and "deleted shot 1" in out


@pytest.mark.parametrize("argv, message", [
    (["shot", "show", "99"], "no shot 99"),
    (["shot", "list", "--session", "9"], "no session 9"),
    (["shot", "list", "--session", "1", "--player", "Nobody"], "no player named 'Nobody'"),
    (["shot", "move", "1", "77", "--player", "Sam Okafor"], "no shot 77"),
    (["shot", "move", "1", "--player", "Nobody"], "no player named 'Nobody'"),
    (["shot", "move", "1", "--target", "mid"], "session 1 has no target 'mid'; its targets: near, far"),
    (["shot", "move", "1", "--session", "2"], "session 2 has no target 'near'"),
    (["shot", "move", "1", "--session", "8", "--target", "far"], "no session 8"),
    (["shot", "move", "1"], "nothing to change"),
    (["shot", "exclude", "1", "66", "--reason", "x"], "no shot 66"),
    (["shot", "exclude", "1", "--reason", " "], "exclusion reason must not be empty"),
    (["shot", "include", "1"], "shot 1 is not excluded by staff"),
    (["shot", "include", "4"], "shot 4 is not excluded by staff (insufficient data"),
    (["shot", "delete", "1", "55", "--yes"], "no shot 55"),
    (["shot", "undo-import", "--batch", "9", "--yes"], "no import batch 9"),
    (["session", "edit", "9", "--facility", "x"], "no session 9"),
    (["session", "edit", "1"], "nothing to change"),
    (["session", "edit", "1", "--remove-target", "near"], "target 'near' of session 1 has 5 shot(s)"),
    (["session", "edit", "1", "--remove-target", "mid"], "session 1 has no target 'mid'"),
    (["session", "edit", "1", "--edit-target", "mid:dy=3"], "session 1 has no target 'mid'"),
    (["session", "edit", "1", "--edit-target", "near:colour=red"], "unknown entry 'colour=red'"),
    (["session", "edit", "1", "--add-target", "far:0,1,0"], "repeated: far"),
    (["session", "edit", "1", "--date", "2026-13-01"], "date must be an ISO date"),
    (["session", "edit", "1", "--pressure", "1013"], "pressure must be between 50000 and 120000 Pa"),
    (["session", "edit", "1", "--clear-air", "--temperature", "4"], "ambiguous"),
    (["session", "delete", "9", "--yes"], "no session 9"),
    (["session", "delete", "1"], "add --yes"),
    (["session", "new", "--like", "9"], "no session 9"),
    (["session", "new", "--target", "near:1,2,3"], "give --date"),
    (["session", "new", "--date", "2026-01-01"], "give at least one --target"),
])
def test_bad_input_is_one_line_exit_2_and_changes_nothing(d, capsys, argv, message):
    before = everything(capsys, d)
    code, out, err = run(capsys, *argv, "--data", d)
    assert code == 2, (argv, out, err)
    assert message in err and err.startswith("puckapp: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert everything(capsys, d)[:3] == before[:3] and len(everything(capsys, d)[3]) == len(before[3])


def test_session_edit_re_analyses_and_says_how_many(d, capsys):
    before = {s["id"]: s for s in js(capsys, "shot", "list", "--session", "1", "--data", d)}
    code, out, err = run(capsys, "session", "edit", "1", "--temperature", "25", "--data", d)
    assert code == 0, err
    from puckapp.physics import air_density

    rho = air_density(0.4, 41.0, 101200.0), air_density(25.0, 41.0, 101200.0)
    assert f"air density kg/m³ {rho[0]:g} → {rho[1]:g}" in out and "re-analysed 5 shot(s)" in out
    res = js(capsys, "session", "edit", "1", "--edit-target", "near:dy=6.5", "--add-target", "mid:2,9,0.76",
             "--facility", "Rink 2", "--reference-marker", "REF", "--data", d)
    assert res["reanalysed"] == 5 and res["session"]["facility"] == "Rink 2"
    assert [t["name"] for t in res["session"]["targets"]] == ["near", "far", "mid"]
    assert res["session"]["targets"][0]["offset_m"] == [2.0, 6.5, 0.76]
    after = {s["id"]: s for s in js(capsys, "shot", "list", "--session", "1", "--data", d)}
    moved = [i for i in after if after[i]["prediction"] and after[i]["prediction"] != before[i]["prediction"]]
    assert len(moved) == 4  # the four ok shots (the fifth is excluded: no prediction)
    res = js(capsys, "session", "edit", "1", "--edit-target", "mid:name=middle,diameter=0.4",
             "--remove-target", "far", "--data", d)
    assert res["reanalysed"] == 0 and "no shot" not in res
    assert [(t["name"], t["diameter_m"]) for t in res["session"]["targets"]][1:] == [("middle", 0.4)]
    res = js(capsys, "session", "edit", "1", "--clear-air", "--data", d)
    assert res["session"]["air_density"] is None and res["session"]["air_density_used"] == pytest.approx(1.29)
    code, out, _ = run(capsys, "session", "show", "1", "--data", d)
    assert "air density: 1.2900 kg/m³ (the default: no air conditions stored)" in out
    entry = js(capsys, "audit", "--session", "1", "--data", d)[0]
    assert entry["action"] == "session.edit" and "air density" in entry["summary"]


def test_session_new_like_and_delete(d, capsys):
    like = js(capsys, "session", "new", "--like", "1", "--date", "2026-12-05", "--data", d)
    assert like["id"] == 3 and like["date"] == "2026-12-05" and like["reference_marker"] == "REF"
    assert [t["name"] for t in like["targets"]] == ["near", "far"]
    assert like["air_density"] == pytest.approx(js(capsys, "session", "show", "1", "--data", d)["air_density"])
    other = js(capsys, "session", "new", "--like", "1", "--date", "2026-12-06", "--target", "wall:0,4,1",
               "--facility", "Gym", "--data", d)
    assert [t["name"] for t in other["targets"]] == ["wall"] and other["facility"] == "Gym"
    assert js(capsys, "session", "delete", "1", "--yes", "--data", d) == {"deleted": 1, "shots_deleted": 5}
    assert [s["id"] for s in js(capsys, "session", "list", "--data", d)] == [4, 3, 2]
    # a new session after a deletion never takes a deleted session's id
    assert js(capsys, "session", "new", "--date", "2027-01-01", "--target", "a:0,1,0", "--data", d)["id"] == 5
