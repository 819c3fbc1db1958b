"""`puckapp report --session ID --summary`: one staff report of every player on a session, whose
per-player figures agree with each player's own report, never overwriting another report."""

from __future__ import annotations

import json

import numpy as np

from puckapp.cli.main import main
from puckapp.report.naming import report_identity

from .conftest import add_fake_shot, make_store, page_texts, pdf_text

REASON = "insufficient data: puck marker(s) base_right missing in 12 of 14 frames"
NAMES = (("Alex Tremblay", "L"), ("李娜", "R"), ("Ōkubo Łucja", "L"))


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _store(tmp_path):
    store, (s1, s2) = make_store(tmp_path, players=NAMES)
    rng = np.random.default_rng(3)
    for k, (name, _) in enumerate(NAMES):
        for i in range(6 + 2 * k):
            x, z = rng.normal(8.0 * k - 8.0, 12.0), rng.normal(5.0, 10.0)
            add_fake_shot(store, tmp_path, name, s1, float(x), float(z), shot_type="wrist" if i % 3 else "slap",
                          target="near" if i % 2 else "far", measured=(float(x) - 0.3, float(z) + 0.2),
                          speed=26.0 + k)
        add_fake_shot(store, tmp_path, name, s2, 1.0, 1.0)  # another session: not in the summary
    add_fake_shot(store, tmp_path, "李娜", s1, status="excluded", reasons=(REASON,))
    store.close()
    return tmp_path / "data", s1, s2


def test_the_summary_has_every_player_and_agrees_with_their_own_reports(tmp_path, capsys):
    data, s1, _ = _store(tmp_path)
    rc, out, err = run(capsys, "report", "--session", s1, "--summary", "--out", str(tmp_path / "r") + "/", "--data", data,
                       "--json")
    assert rc == 0, err
    summary = json.loads(out)
    assert summary["n_shots"] == 6 + 8 + 10 and summary["n_excluded"] == 1
    path = tmp_path / "r" / "Session_s1_2026-11-14_summary.pdf"
    assert summary["pdf"] == str(path) and path.exists()
    rows = {r["name"]: r for r in summary["players"]}
    assert list(rows) == ["Alex Tremblay", "Ōkubo Łucja", "李娜"]  # Unicode-aware name order
    assert rows["李娜"]["n_excluded"] == 1 and rows["Alex Tremblay"]["n_excluded"] == 0
    for name, _ in NAMES:
        rc, out, _ = run(capsys, "report", "--player", name, "--session", s1, "--no-pdf", "--json", "--data", data)
        mine = json.loads(out)
        cells = mine["cells"]
        n = sum(c["n"] for c in cells)
        assert rows[name]["n_ok"] == n == mine["n_shots"]
        hits = sum(c["on_target_pct"] * c["n"] / 100 for c in cells)
        assert abs(rows[name]["on_target_pct"] - 100 * hits / n) < 1e-9
        mean_r = sum(c["mean_radial_cm"] * c["n"] for c in cells) / n
        assert abs(rows[name]["mean_radial_cm"] - mean_r) < 1e-9
        rms = np.sqrt(sum(c["rms_radial_cm"] ** 2 * c["n"] for c in cells) / n)
        assert abs(rows[name]["rms_radial_cm"] - rms) < 1e-9
    text = pdf_text(path)
    assert "Session Accuracy Report" in text and "Staff report" in text
    for name, _ in NAMES:
        assert name in text  # Latin-extended and CJK names come back from the text layer
    assert "base_right missing" in text  # the excluded shot, with its player, on the staff pages
    pages = page_texts(path)
    assert "Players" in pages[0] and "Mean absolute error" in " ".join(pages)
    assert report_identity(path) == "puckapp-report player=0 scope=s1_2026-11-14 kind=session"


def test_the_summary_replaces_itself_only_and_bad_choices_are_one_line(tmp_path, capsys):
    data, s1, s2 = _store(tmp_path)
    out = tmp_path / "day.pdf"
    assert run(capsys, "report", "--session", s1, "--summary", "--out", out, "--data", data)[0] == 0
    rc, text, _ = run(capsys, "report", "--session", s1, "--summary", "--out", out, "--data", data)
    assert rc == 0 and "replaced" in text
    first = out.read_bytes()
    for argv in (["--session", s2, "--summary"],                      # another session's summary
                 ["--player", "Alex Tremblay", "--session", s1]):     # a player's report
        rc, _, err = run(capsys, "report", *argv, "--out", out, "--data", data)
        assert rc == 2 and "not overwritten" in err and err.count("\n") == 1
        assert out.read_bytes() == first
    assert report_identity(out) == "puckapp-report player=0 scope=s1_2026-11-14 kind=session"
    for argv, words in ((["--summary"], "give --session"), (["--summary", "--session", s1, "--player", "李娜"],
                                                            "leave out --player"),
                        (["--session", s1], "give --player"), (["--summary", "--session", 99], "no session 99")):
        rc, _, err = run(capsys, "report", *argv, "--data", data)
        assert rc == 2 and words in err and err.count("\n") == 1, (argv, err)


def test_a_session_of_excluded_shots_only_or_of_none_at_all(tmp_path, capsys):
    store, (s1, s2) = make_store(tmp_path, players=[("Alex Tremblay", "L"), ("Sam Okafor", "R")])
    add_fake_shot(store, tmp_path, "Sam Okafor", s1, status="excluded", reasons=(REASON,))
    store.close()
    data = tmp_path / "data"
    rc, out, err = run(capsys, "report", "--session", s1, "--summary", "--out", tmp_path / "s1.pdf", "--data", data,
                       "--json")
    assert rc == 0, err
    summary = json.loads(out)
    assert summary["n_shots"] == 0 and summary["n_excluded"] == 1
    [row] = summary["players"]
    assert row["name"] == "Sam Okafor" and row["n_ok"] == 0 and row["on_target_pct"] is None
    text = pdf_text(tmp_path / "s1.pdf")
    assert "0 analysed shots, 1 not analysed" in text and "base_right missing" in text
    rc, _, err = run(capsys, "report", "--session", s2, "--summary", "--data", data)
    assert rc == 2 and "has no shots yet" in err and err.count("\n") == 1
