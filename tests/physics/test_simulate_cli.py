"""`puckapp simulate`: the JSON contract, the trajectory CSV and clean errors for bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from puckapp.cli.main import main

BASE = ["simulate", "--speed", "30", "--elevation", "7", "--azimuth", "0", "--aoa", "20", "--spin", "25"]


def run(capsys, *extra):
    code = main([*BASE, *extra])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_contract(capsys):
    code, out, _ = run(capsys, "--target-distance", "10", "--json")
    assert code == 0
    d = json.loads(out)
    for key in ("t_s", "position_m", "velocity_mps", "speed_mps", "aoa_deg", "spin_rps", "hit_ice", "stopped_by"):
        assert key in d
    assert d["stopped_by"] == "plane" and d["hit_ice"] is False
    assert d["position_m"][1] == pytest.approx(10.0, abs=1e-9)
    assert 0.3 < d["t_s"] < 0.4 and 24 < d["spin_rps"] < 25


def test_time_stop_and_options(capsys):
    code, out, _ = run(capsys, "--time", "0.3", "--json", "--magnus", "--scale", "CL=1.1,CD=0.9",
                       "--wind", "0,-5,0", "--rho", "1.2", "--position", "0,0,0.02")
    d = json.loads(out)
    assert code == 0 and d["stopped_by"] == "time" and d["t_s"] == pytest.approx(0.3)


def test_ice_is_reported(capsys):
    code, out, _ = run(capsys, "--target-distance", "15", "--position", "0,0,0.3", "--elevation", "-5")
    # --elevation given twice: argparse takes the last one.
    assert code == 0 and "hit the ice" in out


def test_air_from_conditions_matches_rho(capsys):
    _, a, _ = run(capsys, "--time", "0.3", "--json", "--temperature", "0.23", "--humidity", "40.8",
                  "--pressure", "101325")
    _, b, _ = run(capsys, "--time", "0.3", "--json", "--rho", "1.2907374936")
    assert json.loads(a)["position_m"] == pytest.approx(json.loads(b)["position_m"], abs=1e-9)


def test_trajectory_csv(capsys, tmp_path):
    out = tmp_path / "t.csv"
    code, _, _ = run(capsys, "--target-distance", "10", "--trajectory", str(out))
    rows = list(csv.reader(out.open()))
    assert code == 0 and rows[0][:4] == ["t_s", "x_m", "y_m", "z_m"] and "qw" in rows[0] and "alpha_deg" in rows[0]
    assert float(rows[-1][2]) == pytest.approx(10.0, abs=1e-6) and len(rows) > 300


@pytest.mark.parametrize("extra,needle", [
    (["--speed", "-3"], "must be positive"),
    (["--spin", "nan"], "finite"),
    (["--scale", "CX=1.1"], "unknown --scale"),
    (["--coefficients", "/no/such.csv"], "not found"),
    (["--time", "1", "--target-distance", "4"], "not allowed with"),
    (["--rho", "1.2", "--temperature", "10"], "not both"),
    (["--temperature", "10", "--humidity", "40"], "together"),
    (["--humidity", "140", "--temperature", "10", "--pressure", "101325"], "humidity"),
    (["--position", "1,2"], "three"),
    (["--target-distance", "-2"], "not ahead"),
])
def test_bad_input_is_one_line_exit_2(capsys, extra, needle):
    code, out, err = run(capsys, *extra)
    assert code == 2 or code is None
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err


def test_bad_input_via_the_console_script_has_no_traceback(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("alpha_deg,cd,cl,cm\n0,0.3,0,0\nten,0.5,0.1,0.01\n90,1,0,0\n")
    proc = subprocess.run([sys.executable, "-m", "puckapp", *BASE, "--coefficients", str(bad)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and str(bad) in proc.stderr and "row 3" in proc.stderr
