"""Stored-value corruption for reports (issue 22): one shot's stored JSON gets a hostile value at a
random key; every report path still runs, leaves at most that shot out, and reports the other player
exactly as before. CI runs a few seeded cases; `--long` runs 300."""

from __future__ import annotations

import json
import random
import shutil
import sqlite3
import warnings
from pathlib import Path

import pytest

from puckapp.store import TargetSpec, add_player, create_session, open_store
from puckapp.store.importer import import_captures

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo" / "captures"
VALUES = [1e308, -1e308, 10 ** 400, "abc", None, True, [], {}, [[[[1]]]], -0.0, 1e-320, "NaN", 2 ** 63, "1e308"]
COLUMNS = {"prediction_json": ["x_cm", "z_cm", "radial_cm", "sigma_x_cm", "sigma_z_cm", "corr", "plane_y_m",
                               "time_s", "hit_ice", "target_centre_m"],
           "measured_json": ["x_cm", "z_cm", "y_m", "error_x_cm", "error_z_cm"],
           "launch_json": ["speed_mps", "elevation_deg", "spin_rps", "position_m", "state"]}


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fuzzstore") / "data"
    with open_store(d) as s:
        add_player(s, "Alex Tremblay", "L")
        add_player(s, "Sam Okafor", "R")
        create_session(s, date="2026-11-14", reference_marker="REF", targets=[TargetSpec("near", (2.0, 6.0, 0.76))])
        for player, pattern in (("Alex Tremblay", "s1_alex_wrist_near_0[123]*"), ("Sam Okafor", "s1_sam_wrist_near_0[12]*")):
            import_captures(s, sorted(DEMO.glob(pattern)), session_id=1, player=player, shot_type="wrist",
                            target="near")
    return d


def _reports(d: Path) -> dict:
    from puckapp.report.build import write_player_report, write_session_report
    from puckapp.report.export import shots_frame
    from puckapp.store import list_shots
    from puckapp.tui.core import impact_cm, radial_cm

    out = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with open_store(d, create=False) as store:
            for player in ("Alex Tremblay", "Sam Okafor"):
                for staff in (False, True):
                    r = write_player_report(store, player, write_pdf=False, staff=staff)
                    out[(player, staff)] = (r.n_shots, [c.__dict__ if hasattr(c, "__dict__") else repr(c)
                                                        for c in r.cells])
            out["summary"] = write_session_report(store, 1, write_pdf=False).n_shots
            frame = shots_frame(store)
            out["export"] = len(frame)
            for s in list_shots(store):
                impact_cm(s), radial_cm(s)
    out["warnings"] = [str(w.message) for w in caught]
    return out


def _corrupt(d: Path, r: random.Random) -> str:
    conn = sqlite3.connect(d / "puckapp.sqlite3")
    try:
        ids = [i for (i,) in conn.execute("SELECT s.id FROM shots s JOIN players p ON p.id = s.player_id "
                                          "WHERE p.name = 'Alex Tremblay'")]
        shot = r.choice(ids)
        column = r.choice(list(COLUMNS))
        key = r.choice(COLUMNS[column])
        value = r.choice(VALUES)
        doc = json.loads(conn.execute(f"SELECT {column} FROM shots WHERE id = ?", (shot,)).fetchone()[0] or "{}")
        doc[key] = "@V@"
        text = json.dumps(doc).replace('"@V@"', str(value) if isinstance(value, int) and not isinstance(value, bool)
                                       else json.dumps(value))
        conn.execute(f"UPDATE shots SET {column} = ? WHERE id = ?", (text, shot))
        conn.commit()
        return f"shot {shot} {column}.{key} = {str(value)[:20]}"
    finally:
        conn.close()


def _run(template: Path, tmp_path: Path, cases: int, seed: int) -> None:
    base = _reports(template)
    for i in range(cases):
        r = random.Random(f"{seed}-{i}")
        d = tmp_path / f"c{i}"
        shutil.copytree(template, d)
        what = _corrupt(d, r)
        got = _reports(d)  # never raises
        for staff in (False, True):
            assert got[("Sam Okafor", staff)][0] == base[("Sam Okafor", staff)][0], what
        assert got[("Sam Okafor", False)] == base[("Sam Okafor", False)], what
        assert base[("Alex Tremblay", False)][0] - 1 <= got[("Alex Tremblay", False)][0], what
        assert got["export"] >= base["export"] - 1, what
        assert all("\n" not in w for w in got["warnings"]), what
        shutil.rmtree(d)


def test_stored_value_corruption_short(template, tmp_path):
    _run(template, tmp_path, cases=6, seed=2026)


@pytest.mark.long
def test_stored_value_corruption_long(template, tmp_path):
    _run(template, tmp_path, cases=300, seed=22)
