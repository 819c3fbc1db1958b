"""`puckapp export`: read back with pandas, the file equals the store row for row, value for value."""

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from puckapp.cli.main import main
from puckapp.report.export import COLUMN_NAMES, REASON_SEPARATOR, read_export, shots_frame
from puckapp.store import list_players, list_sessions, list_shots, open_store

from .conftest import add_fake_shot, make_store

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "sessions" / "demo"


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture()
def data(tmp_path, capsys):
    """Demo captures (one excluded among them) plus made-up shots with Unicode names."""
    manifest = json.loads((DEMO / "manifest.json").read_text())
    store, (s1, s2) = make_store(tmp_path, players=[("Alex Tremblay", "L"), ("Анна Иванова", "R")])
    add_fake_shot(store, tmp_path, "Анна Иванова", s2, -12.5, 3.25, shot_type="slap", target="far",
                  measured=(-11.0, 3.0), magnus=True)
    add_fake_shot(store, tmp_path, "Анна Иванова", s1, status="excluded",
                  reasons=["insufficient data: marker a missing", "wobble 40 deg; too large"])
    store.close()
    d = tmp_path / "data"
    files = [str(DEMO / s["file"]) for s in manifest["sessions"][0]["shots"]
             if s["player"] == "Alex Tremblay" and s["shot_type"] == "wrist" and s["target"] == "near"][:5]
    code, _, err = run(capsys, "import", *files, "--session", s1, "--player", "Alex Tremblay",
                       "--shot-type", "wrist", "--target", "near", "--data", d)
    assert code == 0, err
    return d, s1, s2


def _expected(store, shots):
    players = {p.id: p for p in list_players(store)}
    sessions = {s.id: s for s in list_sessions(store)}
    return players, sessions


@pytest.mark.parametrize("fmt", ["csv", "parquet", "json"])
def test_export_read_back_equals_the_store(data, capsys, tmp_path, fmt):
    d, s1, s2 = data
    out = tmp_path / f"all.{fmt}"
    code, text, err = run(capsys, "export", "--all", "--format", fmt, "--out", out, "--data", d, "--json")
    assert code == 0, err
    summary = json.loads(text)
    df = read_export(out, fmt)
    with open_store(d, create=False) as store:
        shots = list_shots(store)
        players, sessions = _expected(store, shots)
    assert summary["rows"] == len(df) == len(shots) == 7
    assert list(df.columns) == list(COLUMN_NAMES)
    by_id = {s.id: s for s in shots}
    # Sessions in date order, then player, then shot id.
    order = [(sessions[by_id[i].session_id].date, by_id[i].session_id) for i in df["shot_id"]]
    assert order == sorted(order)
    for row in df.to_dict(orient="records"):
        s = by_id[row["shot_id"]]
        pred, launch, meas, opts = s.prediction or {}, s.launch or {}, s.measured or {}, s.model_options
        assert row["player"] == players[s.player_id].name and row["hand"] == players[s.player_id].hand
        assert row["session_id"] == s.session_id and row["date"] == sessions[s.session_id].date
        assert (row["target"], row["shot_type"], row["file"]) == (s.target, s.shot_type, s.original_name)
        assert row["status"] == s.status
        expect_reasons = REASON_SEPARATOR.join(s.reasons) if s.reasons else None
        assert (None if pd.isna(row["reasons"]) else row["reasons"]) == expect_reasons
        for col, src, key in (("launch_speed_mps", launch, "speed_mps"), ("elevation_deg", launch, "elevation_deg"),
                              ("azimuth_deg", launch, "azimuth_deg"), ("aoa_deg", launch, "aoa_deg"),
                              ("spin_rps", launch, "spin_rps"), ("predicted_x_cm", pred, "x_cm"),
                              ("predicted_z_cm", pred, "z_cm"), ("predicted_radial_cm", pred, "radial_cm"),
                              ("predicted_time_s", pred, "time_s"), ("measured_x_cm", meas, "x_cm"),
                              ("measured_z_cm", meas, "z_cm"), ("error_x_cm", meas, "error_x_cm"),
                              ("error_z_cm", meas, "error_z_cm"), ("model_rho_kg_m3", opts, "rho")):
            if key in src and src[key] is not None:
                assert row[col] == src[key], col        # exact: no rounding on the way
            else:
                assert math.isnan(row[col]), col
        pos = launch.get("position_m")
        if pos:
            assert (row["release_x_m"], row["release_y_m"], row["release_z_m"]) == tuple(pos)
        assert (None if pd.isna(row["hit_ice"]) else row["hit_ice"]) == pred.get("hit_ice")
        assert row["model_magnus"] == opts["magnus"] and row["model_aero"] == opts["aero"]
    anna = df[df["player"] == "Анна Иванова"]
    assert set(anna["status"]) == {"ok", "excluded"}
    assert "wobble 40 deg; too large" in anna[anna["status"] == "excluded"]["reasons"].iloc[0]


def test_csv_parquet_and_json_are_the_same_table(data, capsys, tmp_path):
    d, s1, s2 = data
    frames = []
    for fmt in ("csv", "parquet", "json"):
        out = tmp_path / f"x.{fmt}"
        assert run(capsys, "export", "--player", "Alex Tremblay", "--format", fmt, "--out", out,
                   "--data", d)[0] == 0
        frames.append(read_export(out, fmt))
    for other in frames[1:]:
        pd.testing.assert_frame_equal(frames[0], other, check_exact=True)
    assert set(frames[0]["player"]) == {"Alex Tremblay"} and len(frames[0]) == 5


def test_session_and_player_selections(data, capsys, tmp_path):
    d, s1, s2 = data
    with open_store(d, create=False) as store:
        assert set(shots_frame(store, session_id=s2)["session_id"]) == {s2}
        both = shots_frame(store, session_id=s1, player="Анна Иванова")
        assert len(both) == 1 and both["status"].iloc[0] == "excluded"
    code, text, _ = run(capsys, "export", "--session", s1, "--format", "csv", "--out",
                        tmp_path / "s1.csv", "--data", d)
    assert code == 0 and "exported 6 shot(s)" in text


@pytest.mark.parametrize("argv,needle", [
    (["--player", "Nobody"], "no player named 'Nobody'"),
    (["--session", "99"], "no session 99"),
    ([], "choose what to export"),
    (["--all", "--player", "Alex Tremblay"], "--all exports every shot"),
])
def test_bad_selection_is_a_one_line_error(data, capsys, tmp_path, argv, needle):
    d, _, _ = data
    code, _, err = run(capsys, "export", *argv, "--format", "csv", "--out", tmp_path / "x.csv", "--data", d)
    assert code == 2 and needle in err and err.count("\n") == 1
    assert not (tmp_path / "x.csv").exists()


def test_unwritable_out_is_a_one_line_error(data, capsys, tmp_path):
    d, _, _ = data
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    for out in (blocker / "x.csv", tmp_path):
        code, _, err = run(capsys, "export", "--all", "--format", "csv", "--out", out, "--data", d)
        assert code == 2 and err.startswith("puckapp: error: ") and err.count("\n") == 1
        assert str(out) in err
    code, _, err = run(capsys, "export", "--all", "--format", "xlsx", "--out", tmp_path / "x", "--data", d)
    assert code == 2 and err.count("\n") == 1
    assert not list(tmp_path.glob(".*.part"))


def test_a_shot_excluded_by_staff_is_counted_so_in_report_and_export(data, capsys, tmp_path):
    d, s1, s2 = data
    with open_store(d, create=False) as store:
        shot = next(s for s in list_shots(store, s1, "Alex Tremblay") if s.status == "ok")
    code, _, err = run(capsys, "shot", "exclude", shot.id, "--reason", "stick broke on release", "--data", d)
    assert code == 0, err
    out = tmp_path / "x.csv"
    assert run(capsys, "export", "--player", "Alex Tremblay", "--format", "csv", "--out", out, "--data", d)[0] == 0
    row = read_export(out, "csv").set_index("shot_id").loc[shot.id]
    assert row["status"] == "excluded" and bool(row["excluded_by_staff"])
    assert row["staff_reason"] == "stick broke on release"
    assert row["reasons"].startswith("excluded by staff: stick broke on release")
    code, text, err = run(capsys, "report", "--player", "Alex Tremblay", "--session", s1, "--staff",
                          "--out", tmp_path / "r.pdf", "--data", d, "--json")
    assert code == 0, err
    summary = json.loads(text)
    assert any(r.startswith("excluded by staff") for e in summary["excluded"] for r in e["reasons"])
    from .conftest import pdf_text
    assert "excluded by staff" in pdf_text(Path(summary["pdf"]))


def test_excluded_rows_never_count_on_target_and_excel_csv_has_a_bom(data, capsys, tmp_path):
    d, _, _ = data
    out = tmp_path / "x.csv"
    code, _, err = run(capsys, "export", "--all", "--format", "csv", "--excel", "--out", out, "--data", d)
    assert code == 0, err
    raw = out.read_bytes()
    assert raw.startswith(b"\xef\xbb\xbf") and "Анна Иванова".encode() in raw
    df = read_export(out)
    assert list(df.columns) == list(COLUMN_NAMES)                  # the BOM is not in the first name
    assert df.loc[df.status != "ok", "on_target"].isna().all()
    assert df.loc[df.status == "ok", "on_target"].notna().all()
    plain = tmp_path / "p.csv"
    assert run(capsys, "export", "--all", "--format", "csv", "--out", plain, "--data", d)[0] == 0
    assert not plain.read_bytes().startswith(b"\xef\xbb\xbf")
    code, _, err = run(capsys, "export", "--all", "--format", "json", "--excel", "--out", tmp_path / "j",
                       "--data", d)
    assert code == 2 and "--excel" in err and len(err.strip().splitlines()) == 1


def test_import_says_excluded_once(tmp_path, capsys):
    manifest = json.loads((DEMO / "manifest.json").read_text())
    store, (s1, _) = make_store(tmp_path, players=[("Alex Tremblay", "L")])
    store.close()
    shot = next(s for s in manifest["sessions"][0]["shots"] if s["file"].endswith("alex_wrist_near_04.c3d"))
    code, out, err = run(capsys, "import", DEMO / shot["file"], "--session", s1, "--player", "Alex Tremblay",
                         "--shot-type", "wrist", "--target", "near", "--data", tmp_path / "data")
    assert code == 0, err
    assert "excluded:" in out and "excluded: excluded:" not in out
