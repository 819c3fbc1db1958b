"""Reports from a store through `puckapp report`: 0, 1 and 500 shots, names, files never clobbered."""

import json
import math

import numpy as np
import pytest

from puckapp.cli.main import main
from puckapp.report.build import write_player_report
from puckapp.report.naming import MAX_NAME_BYTES, report_identity

from .conftest import add_fake_shot, make_store, page_count, page_texts, pdf_text

REASON = "insufficient data: puck marker(s) base_right missing in 12 of 14 frames"


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_zero_analysed_shots_counts_the_excluded_and_gives_reasons(tmp_path, capsys):
    store, (s1, _) = make_store(tmp_path)
    for i in range(4):
        add_fake_shot(store, tmp_path, "Alex Tremblay", s1, status="excluded", reasons=[REASON])
    add_fake_shot(store, tmp_path, "Alex Tremblay", s1, status="excluded",
                  reasons=["out of range: launch speed 80 m/s"])
    store.close()
    data = tmp_path / "data"
    code, out, err = run(capsys, "report", "--player", "Alex Tremblay", "--session", s1,
                         "--out", str(tmp_path / "r") + "/", "--data", data)
    assert code == 0, err
    assert "no analysed shots" in out and "5 shots recorded, none analysed" in out
    assert f"4 shots: {REASON}" in out and "1 shot: out of range" in out
    pdf = next((tmp_path / "r").glob("*.pdf"))
    text = pdf_text(pdf)
    assert "No analysed shots" in text and "None of the 5 recorded shots could be analysed" in text
    assert "4 shots: insufficient data" in text and "1 shot: out of range" in text
    assert text.count(".csv") >= 5                         # each file listed with its reason
    code, out, _ = run(capsys, "report", "--player", "Alex Tremblay", "--session", s1, "--json",
                       "--no-pdf", "--data", data)
    rep = json.loads(out)
    assert rep["n_shots"] == 0 and rep["n_excluded"] == 5 and rep["excluded"][0]["reasons"] == [REASON]


def test_no_shots_at_all_is_a_clean_error(tmp_path, capsys):
    store, _ = make_store(tmp_path)
    store.close()
    code, _, err = run(capsys, "report", "--player", "Alex Tremblay", "--data", tmp_path / "data")
    assert code == 2 and "no analysed shots" in err and "nothing to report" in err
    assert err.count("\n") == 1


def test_one_shot_draws_no_statistics_plots_and_says_1_shot(tmp_path, capsys):
    store, (s1, s2) = make_store(tmp_path)
    add_fake_shot(store, tmp_path, "Alex Tremblay", s2, 12.0, 30.0, measured=(11.0, 29.5))
    store.close()
    code, out, err = run(capsys, "report", "--player", "Alex Tremblay", "--session", s2, "--staff",
                         "--out", tmp_path / "one.pdf", "--data", tmp_path / "data")
    assert code == 0, err
    text = pdf_text(tmp_path / "one.pdf")
    assert "1 of 1 shot hit" not in text and "0 of 1 shot hit" in text
    assert "For 1 shot the puck position" in text and "1 shots" not in text
    assert "Spread needs at least two shots" in text
    assert "grouping circle" not in text                 # nothing drawn, so not in the legend
    assert "need at least three measured shots" in text  # no Bland-Altman plots
    assert "Near target \u00b7 1 shot" in text


def test_500_shots_report_with_density_shading(tmp_path, capsys):
    store, (s1, s2) = make_store(tmp_path)
    rng = np.random.default_rng(1)
    for i in range(500):
        x, z = rng.normal(-5, 25), rng.normal(8, 18)
        add_fake_shot(store, tmp_path, "Alex Tremblay", s2, float(x), float(z),
                      shot_type="wrist" if i % 3 else "slap", target="near" if i % 4 else "far",
                      measured=(float(x) - 1.2, float(z) + 0.3) if i % 2 else None)
    res = write_player_report(store, "Alex Tremblay", s2, directory=tmp_path / "rep")
    staff = write_player_report(store, "Alex Tremblay", s2, directory=tmp_path / "rep", staff=True)
    store.close()
    assert res.n_shots == 500 and page_count(res.path) <= 3
    text = pdf_text(res.path)
    assert "every shot is in the staff report" in text      # 500 rows are not for handing over
    assert "500 analysed shots" in text and "Near target \u00b7 375 shots" in text
    assert "Shading: more shots" in text
    assert "Bland\u2013Altman plots" in pdf_text(staff.path) and page_count(staff.path) > 2


def test_names_that_normalise_alike_get_two_files(tmp_path, capsys):
    # NFC and NFD spellings of the same name, and two Cyrillic names that differ only by case:
    # each pair would become one file name without the player id. puckapp now refuses the second
    # name of such a pair (names are unique under Unicode case folding and NFC), but a store made by
    # an older puckapp keeps both players (the migration keeps both rows), so reports must still work.
    from puckapp.errors import PuckappError
    from puckapp.store import add_player
    from puckapp.store.schema import name_key

    people = [("Jos\u00e9 Nu\u00f1ez", "L"), ("Jose\u0301 Nun\u0303ez", "R"),
              ("Анна Иванова", "L"), ("АННА ИВАНОВА", "R"), ("Anna/Ivanova", "R"), ("Anna Ivanova", "L")]
    store, (s1, _) = make_store(tmp_path, players=())
    ids = []
    for i, (name, hand) in enumerate(people):
        if i in (1, 3):  # the look-alike: refused today, present in an older store
            with pytest.raises(PuckappError, match="already exists"):
                add_player(store, name, hand)
            with store.transaction() as conn:
                cur = conn.execute("INSERT INTO players (name, hand, notes, created_at, name_key) "
                                   "VALUES (?, ?, '', '2026-01-01T00:00:00+00:00', ?)",
                                   (name, hand, f"{name_key(name)}\x00{i}"))
                ids.append(int(cur.lastrowid))
        else:
            ids.append(add_player(store, name, hand).id)
    for pid in ids:
        add_fake_shot(store, tmp_path, pid, s1, 5.0, 5.0)
    paths = [write_player_report(store, pid, s1, directory=tmp_path / "rep").path for pid in ids]
    store.close()
    assert len({p.name.casefold() for p in paths}) == len(people)
    assert paths[2].name.startswith("Анна_Иванова_p3_s1_2026-11-14")
    for p, (name, _) in zip(paths, people):
        assert p.exists() and len(p.name.encode()) <= MAX_NAME_BYTES
        import unicodedata
        assert unicodedata.normalize("NFC", p.name) == p.name
        assert unicodedata.normalize("NFC", name) in pdf_text(p)


def test_a_315_character_name_works(tmp_path, capsys):
    name = ("Ōtani-Παπαδοπούλου-Иванова " * 12)[:315]
    store, (s1, _) = make_store(tmp_path, players=[(name, "L")])
    for i in range(3):
        add_fake_shot(store, tmp_path, name, s1, 10.0 * i, -5.0 * i)
    store.close()
    code, out, err = run(capsys, "report", "--player", name, "--session", s1, "--out",
                         str(tmp_path / "rep") + "/", "--data", tmp_path / "data")
    assert code == 0, err
    pdf = next((tmp_path / "rep").glob("*.pdf"))
    assert len(pdf.name.encode()) <= MAX_NAME_BYTES and pdf.name.endswith("_p1_s1_2026-11-14.pdf")
    pages = page_texts(pdf)
    assert name.split()[0] in pages[0]
    assert all("\u2026" in p and f"Page {i} of {len(pages)}" in p for i, p in enumerate(pages, 1))


def test_regenerating_replaces_and_another_report_is_never_overwritten(tmp_path, capsys):
    store, (s1, s2) = make_store(tmp_path, players=[("Alex Tremblay", "L"), ("Sam Okafor", "R")])
    for sid in (s1, s2):
        add_fake_shot(store, tmp_path, "Alex Tremblay", sid, 4.0, 2.0)
        add_fake_shot(store, tmp_path, "Sam Okafor", sid, -4.0, 2.0)
    store.close()
    data = tmp_path / "data"
    out = tmp_path / "alex.pdf"
    code, text, _ = run(capsys, "report", "--player", "Alex Tremblay", "--session", s1, "--out", out,
                        "--data", data)
    assert code == 0 and "written to" in text
    first = out.read_bytes()
    code, text, _ = run(capsys, "report", "--player", "Alex Tremblay", "--session", s1, "--out", out,
                        "--data", data, "--json")
    assert code == 0 and json.loads(text)["replaced"] is True
    code, text, _ = run(capsys, "report", "--player", "Alex Tremblay", "--session", s1, "--out", out,
                        "--data", data)
    assert "replaced" in text
    for argv in (["--player", "Sam Okafor", "--session", s1],          # another player
                 ["--player", "Alex Tremblay", "--session", s2],       # another session
                 ["--player", "Alex Tremblay", "--session", s1, "--staff"]):  # the staff report
        code, _, err = run(capsys, "report", *argv, "--out", out, "--data", data)
        assert code == 2 and "not overwritten" in err and err.count("\n") == 1
        assert out.read_bytes() == first
    assert report_identity(out) == "puckapp-report player=1 scope=s1_2026-11-14 kind=player"
    # Default names: every player, session and kind has its own file.
    for argv in (["--player", "Alex Tremblay", "--session", s1], ["--player", "Sam Okafor", "--session", s1],
                 ["--player", "Alex Tremblay", "--session", s2], ["--player", "Alex Tremblay", "--staff"],
                 ["--player", "Alex Tremblay"]):
        assert run(capsys, "report", *argv, "--out", str(tmp_path / "all") + "/", "--data", data)[0] == 0
    names = sorted(p.name for p in (tmp_path / "all").glob("*.pdf"))
    assert names == ["Alex_Tremblay_p1_2026-11-14_to_2026-12-12.pdf",
                     "Alex_Tremblay_p1_2026-11-14_to_2026-12-12_staff.pdf",
                     "Alex_Tremblay_p1_s1_2026-11-14.pdf", "Alex_Tremblay_p1_s2_2026-12-12.pdf",
                     "Sam_Okafor_p2_s1_2026-11-14.pdf"]


def test_sessions_in_date_order_and_units(tmp_path):
    # Sessions created newest first still read oldest first.
    store, (late, early) = make_store(tmp_path, dates=("2026-12-12", "2026-11-14"))
    add_fake_shot(store, tmp_path, "Alex Tremblay", late, 3.0, 1.0)
    add_fake_shot(store, tmp_path, "Alex Tremblay", early, 6.0, 1.0)
    res = write_player_report(store, "Alex Tremblay", directory=tmp_path / "rep")
    store.close()
    text = pdf_text(res.path)
    assert text.index("14 Nov 2026: 0.4 \u00b0C") < text.index("12 Dec 2026: 0.4 \u00b0C")
    assert "kg/m\u00b3" in text and "degC" not in text and "kg/m3" not in text
    assert "28.0 (101)" in text                               # m/s with km/h beside it
    assert "2026-11-14" not in text                            # one date format throughout
    assert math.isclose(res.cells[0].mean_lr_cm, 4.5)
