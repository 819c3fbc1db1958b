"""The validation-study generator: an independent truth, captures that import with measured positions,
and a commands.sh that loads the study with the plain `puckapp import`."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import puckapp
from puckapp.capture.study import StudyPlayer, StudySpec, make_study
from puckapp.capture.truth import TruthModel, fly_truth
from puckapp.cli.main import main
from puckapp.physics import ModelParams, Stop, launch_from_angles, simulate
from puckapp.store import list_shots, open_store


def _at_plane(flights, i, y):
    t, state = flights.plane_crossing(i, y)
    return state[:3]


def test_truth_without_air_is_the_parabola():
    launch = launch_from_angles(28, 8, 3, 20, 22, (0.1, 0.0, 0.05))
    still = TruthModel(lift_factor=0, drag_factor=1e-9, pitch_factor=0, magnus_k=0)
    y = fly_truth([launch], still, 1.29, 0.3).states(0.3)[:, 0]
    expect = np.array(launch.position) + 0.3 * np.array(launch.velocity) - [0, 0, 0.5 * 9.81 * 0.09]
    assert np.allclose(y[0:3], expect, atol=1e-7)


def test_truth_is_not_puckapps_model_but_close_to_its_equivalent():
    launches = [launch_from_angles(30, 7, 0, 20, s) for s in (25.0, -25.0)]
    truth = TruthModel()
    flights = fly_truth(launches, truth, 1.29, 0.5)
    default = [simulate(lau, ModelParams(), Stop(plane_y=9.0)).position for lau in launches]
    equiv = ModelParams(cl_scale=1.25, cd_scale=1.1, cm_scale=0.9, magnus=True, magnus_k=truth.magnus_k / 0.94)
    close = [simulate(lau, equiv, Stop(plane_y=9.0)).position for lau in launches]
    for i, hand in enumerate((1.0, -1.0)):
        real = _at_plane(flights, i, 9.0)
        assert real[2] - default[i][2] > 0.02  # more lift than the table
        assert hand * (default[i][0] - real[0]) > 0.01  # Magnus: left-handed pushed left, right-handed right
        assert np.max(np.abs(np.array(close[i]) - real)) < 0.006


def test_study_captures_import_with_measured_positions_at_the_truth(study, loaded):
    data, ids, summary = loaded
    m = study.manifest
    assert summary["outcomes"] == {"ok": 48, "excluded": 0, "error": 0}
    assert set(m["equivalent_parameters"]) == {"cl_scale", "cd_scale", "cm_scale", "magnus_k"}
    assert m["equivalent_parameters"]["cl_scale"] == pytest.approx(1.25, abs=0.02)
    hands = {p["name"]: p["hand"] for p in m["players"]}
    assert set(hands.values()) == {"L", "R"} and {t["name"] for t in m["targets"]} == {"near", "far"}
    gaps = []
    with open_store(data) as store:
        for s in m["sessions"]:
            shots = list_shots(store, ids[s["name"]])
            assert len(shots) == len(s["shots"]) == 24
            for shot in shots:
                assert shot.status == "ok" and shot.measured and "error_x_cm" in shot.measured
                same = [t["truth_at_plane"] for t in s["shots"] if (t["player"], t["shot_type"], t["target"])
                        == (shot.player, shot.shot_type, shot.target)]
                gap = min(np.hypot(shot.measured["x_cm"] - t["x_cm"], shot.measured["z_cm"] - t["z_cm"])
                          for t in same)
                gaps.append(gap)
                assert 0 < shot.prediction["sigma_z_cm"] < 1
    # The capture measures the truth's crossing as its 0.5 mm marker noise allows: about 0.4 mm RMS
    # (0.40, 0.45, 0.43 mm on seeds 2026, 7, 11; the largest of 48 shots 1.0, 1.0, 1.3 mm).
    assert np.sqrt(np.mean(np.square(gaps))) < 0.06 and max(gaps) < 0.15


def test_commands_sh_loads_the_study_with_the_plain_import_command(tmp_path):
    spec = StudySpec(seed=3, n_sessions=1,
                     players=(StudyPlayer("Ana Lindqvist", "L"), StudyPlayer("Ben Carter", "R")),
                     protocol=(("wrist", "near", 1), ("slap", "far", 1)))
    res = make_study(tmp_path / "small", spec)
    script = (res.folder / "commands.sh").read_text()
    assert script.count("puckapp import ") == 4 and "--shot-type wrist --target near" in script
    # Run it as a person would, with `puckapp` meaning this tree's command.
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    shim = bin_dir / "puckapp"
    shim.write_text(f"#!/bin/sh\nexec {sys.executable} -m puckapp \"$@\"\n")
    shim.chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
           "PUCKAPP_DATA": str(tmp_path / "data"),
           "PYTHONPATH": str(Path(puckapp.__file__).parents[1])}
    done = subprocess.run(["sh", str(res.folder / "commands.sh")], env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    with open_store(tmp_path / "data") as store:
        shots = list_shots(store)
    assert len(shots) == 4 and all(s.status == "ok" and s.measured for s in shots)


def test_study_make_cli_refuses_a_folder_in_use(tmp_path, capsys):
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "x.txt").write_text("x")
    assert main(["study", "make", str(tmp_path / "busy")]) == 2
    assert "must be new or empty" in capsys.readouterr().err
    assert main(["study", "load", str(tmp_path / "nothing")]) == 2
    assert "no study manifest" in capsys.readouterr().err


def test_study_make_json(tmp_path, capsys):
    assert main(["study", "make", str(tmp_path / "s"), "--sessions", "1", "--truth-lift", "1.3",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_shots"] == 24 and out["truth"]["lift_factor"] == 1.3
    assert out["equivalent_parameters"]["cl_scale"] == pytest.approx(1.3, abs=0.03)
