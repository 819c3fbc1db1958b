"""Issue 20's small CLI fixes: `audit --session` lists every change to the session's shots,
`session edit --temperature` alone keeps the other conditions (demo --out DIR/ is tested by
tests/test_release.py)."""

from __future__ import annotations

import json
from pathlib import Path

from puckapp.cli.main import main

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo" / "captures"


def _run(capsys, *argv) -> str:
    assert main(list(argv)) == 0, capsys.readouterr()
    return capsys.readouterr().out


def test_audit_of_a_session_lists_the_changes_to_its_shots(tmp_path, capsys):
    d = str(tmp_path / "data")
    _run(capsys, "--data", d, "player", "add", "Alex Tremblay", "--hand", "L")
    _run(capsys, "--data", d, "session", "new", "--date", "2026-11-14", "--reference-marker", "REF",
         "--target", "near:2,6,0.76")
    _run(capsys, "--data", d, "session", "new", "--date", "2026-11-15", "--reference-marker", "REF",
         "--target", "near:2,6,0.76")
    files = sorted(DEMO.glob("s1_alex_wrist_near_0[1-2]*"))
    _run(capsys, "--data", d, "import", *map(str, files), "--session", "1", "--player", "Alex Tremblay",
         "--shot-type", "wrist", "--target", "near")
    _run(capsys, "--data", d, "shot", "exclude", "1", "--reason", "stick touched the markers")
    entries = json.loads(_run(capsys, "--data", d, "audit", "--session", "1", "--json"))
    actions = [e["action"] for e in entries]
    assert actions.count("shot.import") == 2 and "shot.exclude" in actions and "session.new" in actions
    other = json.loads(_run(capsys, "--data", d, "audit", "--session", "2", "--json"))
    assert [e["action"] for e in other] == ["session.new"]  # nothing of session 1's shots


def test_session_edit_with_the_temperature_alone_keeps_the_other_conditions(tmp_path, capsys):
    d = str(tmp_path / "data")
    _run(capsys, "--data", d, "session", "new", "--date", "2026-11-14", "--target", "near:2,6,0.76")
    _run(capsys, "--data", d, "session", "edit", "1", "--temperature", "12")
    s = json.loads(_run(capsys, "--data", d, "session", "show", "1", "--json"))
    s = s.get("session", s)
    assert (s["temperature_c"], s["humidity_pct"], s["pressure_pa"]) == (12.0, 40.8, 101325.0)
    _run(capsys, "--data", d, "session", "edit", "1", "--humidity", "55")
    s = json.loads(_run(capsys, "--data", d, "session", "show", "1", "--json"))
    s = s.get("session", s)
    assert (s["temperature_c"], s["humidity_pct"], s["pressure_pa"]) == (12.0, 55.0, 101325.0)
