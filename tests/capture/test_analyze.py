"""`analyze` end to end: accuracy on synthetic shots against closed-form truth, formats, the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from puckapp.capture.analyze import AnalysisOptions, analyze_capture, analyze_loaded, predict, summarize
from puckapp.capture.synth import shot_launch, synthesize_shot, write_formats
from puckapp.capture.types import Capture
from puckapp.capture.vicon import write_vicon_csv
from puckapp.cli.main import main
from puckapp.physics import ModelParams

BALLISTIC = ModelParams(aero=False)
# (speed m/s, azimuth deg, aoa deg, spin rev/s): wrist and slap shots, both spin signs
SHOTS = [(22.0, -3.0, 18.0, 22.0), (29.0, 2.0, 21.0, -25.0), (34.0, 1.0, 20.0, 30.0), (31.0, -2.0, 25.0, -35.0)]
SEEDS = range(6)


def elevation_for(speed: float, distance: float, height: float = 0.8) -> float:
    """Elevation that puts a ballistic puck about `height` up at `distance`."""
    t = distance / speed
    return math.degrees(math.atan((height - 0.0127 + 0.5 * 9.81 * t * t) / distance))


def options_for(sc, centre, **kw) -> AnalysisOptions:
    ref = np.array(sc.truth.reference_position)
    return AnalysisOptions(target_offset=tuple(np.array(centre) - ref), **kw)


def _accuracy(distance: float):
    worst = {"impact_cm": 0.0, "speed": 0.0, "spin": 0.0, "aoa": 0.0}
    for seed in SEEDS:
        for speed, az, aoa, spin in SHOTS:
            sc = synthesize_shot(shot_launch(speed, elevation_for(speed, distance), az, aoa, spin),
                                 seed=seed, noise_m=0.0005, rate_hz=240.0)
            a = analyze_loaded(sc.capture, options_for(sc, (0.3, distance, 0.9)), BALLISTIC)
            assert a.status == "ok", a.reasons
            c = np.array(a.target_centre_m)
            true_pos, true_t = sc.truth.at_plane(c[1])  # closed-form parabola
            assert not a.impact.hit_ice
            dx = a.impact.x_cm - (true_pos[0] - c[0]) * 100
            dz = a.impact.z_cm - (true_pos[2] - c[2]) * 100
            worst["impact_cm"] = max(worst["impact_cm"], math.hypot(dx, dz))
            L = a.launch
            assert a.impact.time_s + L.epoch_s - sc.truth.release_time_s == pytest.approx(true_t, abs=1e-3)
            truth = summarize(sc.truth.state_at(L.epoch_s - sc.truth.release_time_s), BALLISTIC, 0, 0, L.fit)
            worst["speed"] = max(worst["speed"], abs(L.speed_mps - truth.speed_mps))
            worst["spin"] = max(worst["spin"], abs(L.spin_rps - truth.spin_rps))
            worst["aoa"] = max(worst["aoa"], abs(L.aoa_deg - truth.aoa_deg))
            assert np.sign(L.spin_rps) == np.sign(spin)
            assert L.elevation_deg == pytest.approx(truth.elevation_deg, abs=0.1)
            assert L.azimuth_deg == pytest.approx(truth.azimuth_deg, abs=0.1)
            assert L.advance_ratio == pytest.approx(0.0381 * abs(2 * math.pi * L.spin_rps) / L.speed_mps)
    return worst


@pytest.mark.parametrize("distance, impact_limit_cm", [(7.5, 0.5), (15.0, 1.0)])
def test_ballistic_accuracy_against_closed_form_truth(distance, impact_limit_cm):
    worst = _accuracy(distance)
    assert worst["impact_cm"] < impact_limit_cm, worst
    assert worst["speed"] < 0.2, worst
    assert worst["spin"] < 0.5, worst
    assert worst["aoa"] < 1.0, worst


def test_aero_shot_analysed_with_aero_lands_near_truth():
    params = ModelParams()
    for seed, spin in ((0, 25.0), (1, -28.0)):
        sc = synthesize_shot(shot_launch(30.0, 6.0, 1.0, 20.0, spin), params=params, seed=seed)
        a = analyze_loaded(sc.capture, options_for(sc, (0.0, 10.0, 0.9)), params)
        assert a.status == "ok"
        c = np.array(a.target_centre_m)
        true_pos, _ = sc.truth.at_plane(c[1])
        err = math.hypot(a.impact.x_cm - (true_pos[0] - c[0]) * 100, a.impact.z_cm - (true_pos[2] - c[2]) * 100)
        assert err < 1.5
        # the same capture flown without aerodynamics lands far away: the test can tell
        b = analyze_loaded(sc.capture, options_for(sc, (0.0, 10.0, 0.9)), BALLISTIC)
        assert abs(b.impact.z_cm - a.impact.z_cm) > 5


def test_measured_position_at_the_evaluation_plane():
    params = ModelParams()
    sc = synthesize_shot(shot_launch(30.0, 6.0, 1.0, 20.0, 25.0), params=params, seed=2, flight_s=0.32)
    a = analyze_loaded(sc.capture, options_for(sc, (0.0, 10.0, 0.9), evaluate_at=7.0), params)
    assert a.status == "ok" and a.measured is not None
    c = np.array(a.target_centre_m)
    true_pos, _ = sc.truth.at_plane(7.0)
    assert a.measured["y_m"] == pytest.approx(7.0)
    assert a.measured["x_cm"] == pytest.approx((true_pos[0] - c[0]) * 100, abs=0.1)
    assert a.measured["z_cm"] == pytest.approx((true_pos[2] - c[2]) * 100, abs=0.1)
    assert a.error["x_cm"] == pytest.approx(a.model_at_eval["x_cm"] - a.measured["x_cm"])
    assert abs(a.error["x_cm"]) < 0.5 and abs(a.error["z_cm"]) < 0.5
    # default evaluation plane (the target plane, 10 m) is not seen by this capture
    b = analyze_loaded(sc.capture, options_for(sc, (0.0, 10.0, 0.9)), params)
    assert b.measured is None and b.error is None and b.status == "ok"


def test_predict_reruns_a_stored_launch():
    sc = synthesize_shot(seed=1)
    a = analyze_loaded(sc.capture, options_for(sc, (0.0, 7.5, 0.9)), BALLISTIC)
    impact, at_eval = predict(a.launch.state, a.target_centre_m, BALLISTIC)
    assert impact == a.impact
    np.testing.assert_allclose(at_eval, a.impact.position_m)
    aero, _ = predict(a.launch.state, a.target_centre_m, ModelParams())
    assert aero.z_cm != pytest.approx(impact.z_cm, abs=1.0)
    _, e5 = predict(a.launch.state, a.target_centre_m, BALLISTIC, evaluate_at=5.0)
    assert e5[1] == pytest.approx(5.0)


def test_three_formats_give_the_same_analysis(tmp_path):
    sc = synthesize_shot(seed=8, flight_s=0.3)
    paths = write_formats(sc.capture, tmp_path)
    opts = options_for(sc, (0.0, 7.5, 0.9), evaluate_at=6.0)
    results = [analyze_capture(p, opts, BALLISTIC) for p in paths.values()]
    base = results[0].to_json()
    for r in results[1:]:
        j = r.to_json()
        assert j["status"] == base["status"] == "ok" and j["release_frame"] == base["release_frame"]
        for key in ("x_cm", "z_cm", "time_s"):
            assert j["impact"][key] == pytest.approx(base["impact"][key], abs=1e-3)
        for key in ("speed_mps", "spin_rps", "aoa_deg"):
            assert j["launch"][key] == pytest.approx(base["launch"][key], abs=1e-4)
        assert j["measured"]["x_cm"] == pytest.approx(base["measured"]["x_cm"], abs=1e-3)


CONTRACT = {"status", "reasons", "file", "rate_hz", "release_frame", "launch", "impact", "measured", "error"}
LAUNCH_KEYS = {"speed_mps", "spin_rps", "aoa_deg", "elevation_deg", "azimuth_deg", "advance_ratio",
               "position_m", "velocity_mps"}
IMPACT_KEYS = {"x_cm", "z_cm", "radial_cm", "time_s", "hit_ice"}


def _offset(sc, centre=(0.0, 7.5, 0.9)) -> str:
    ref = np.array(sc.truth.reference_position)
    return ",".join(f"{v:.6f}" for v in np.array(centre) - ref)


def test_cli_json_lines_and_errors(tmp_path, capsys):
    ok = synthesize_shot(seed=1, flight_s=0.3)
    wob = synthesize_shot(seed=1, wobble_deg=45.0)
    p_ok = write_formats(ok.capture, tmp_path, "ok", ("c3d",))["c3d"]
    p_wob = write_formats(wob.capture, tmp_path, "wob", ("qtm-tsv",))["qtm-tsv"]
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    cap = ok.capture
    keep = [i for i, l in enumerate(cap.labels) if l != "puck:m2"]
    two = tmp_path / "two.csv"
    write_vicon_csv(Capture("", "vicon-csv", cap.rate_hz, 1, tuple(cap.labels[i] for i in keep),
                            cap.xyz[:, keep, :]), two)
    rc = main(["analyze", str(p_ok), str(empty), str(two), str(p_wob), "--target-offset", _offset(ok),
               "--no-aero", "--json", "--evaluate-at", "6"])
    out, err = capsys.readouterr()
    assert rc == 2
    lines = [json.loads(l) for l in out.strip().splitlines()]
    assert [l["file"] for l in lines] == [str(p_ok), str(p_wob)]
    for l in lines:
        assert CONTRACT <= set(l)
        assert LAUNCH_KEYS <= set(l["launch"]) and IMPACT_KEYS <= set(l["impact"])
    assert lines[0]["status"] == "ok" and lines[0]["reasons"] == [] and lines[0]["rate_hz"] == 240.0
    assert set(lines[0]["measured"]) >= {"x_cm", "z_cm"} and set(lines[0]["error"]) == {"x_cm", "z_cm"}
    assert lines[1]["status"] == "excluded" and lines[1]["reasons"][0].startswith("excessive wobble")
    assert lines[1]["measured"] is None and lines[1]["error"] is None
    errs = err.strip().splitlines()
    assert len(errs) == 2
    assert errs[0].startswith("puckapp: error: ") and str(empty) in errs[0]
    assert str(two) in errs[1] and "only 2 of the 3 puck markers" in errs[1]


def test_cli_excluded_only_exits_0_and_text_summary(tmp_path, capsys):
    wob = synthesize_shot(seed=2, wobble_deg=45.0)
    p = write_formats(wob.capture, tmp_path, "wob", ("vicon-csv",))["vicon-csv"]
    assert main(["analyze", str(p), "--target-offset", _offset(wob), "--rho", "1.25"]) == 0
    out = capsys.readouterr().out
    assert "excluded: excessive wobble" in out and "impact" in out and "cm" in out
    # a looser limit from the command line lets it through
    assert main(["analyze", str(p), "--target-offset", _offset(wob), "--max-wobble", "70", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "ok"


def test_cli_marker_set_matching_nothing(tmp_path, capsys):
    sc = synthesize_shot(seed=3)
    p = write_formats(sc.capture, tmp_path, "s", ("vicon-csv",))["vicon-csv"]
    ms = tmp_path / "big.json"
    ms.write_text(json.dumps({"markers": [{"position": [-60, 0, 20]}, {"position": [60, 0, 20]},
                                          {"position": [-20, 70, 20]}]}))
    assert main(["analyze", str(p), "--target-offset", _offset(sc), "--marker-set", str(ms)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(p) in err[0] and "match the marker set" in err[0]
    # explicit marker names and a named reference marker
    assert main(["analyze", str(p), "--target-offset", _offset(sc), "--marker-names",
                 "puck:m1,puck:m2,puck:m3", "--reference-marker", "ref", "--json", "--no-aero"]) == 0
    line = json.loads(capsys.readouterr().out)
    assert line["puck_markers"] == ["puck:m1", "puck:m2", "puck:m3"] and line["reference_marker"] == "ref"


def test_one_second_capture_is_analysed_with_its_uncertainty(tmp_path):
    # Its speed is a `puckapp bench --only capture` figure (capture_analysis_ms), not a test: the
    # team's rule is no wall-clock assertions in tests.
    sc = synthesize_shot(shot_launch(30.0, 7.0, 1.0, 20.0, 25.0), pre_release_s=0.3, flight_s=0.7, seed=1)
    p = write_formats(sc.capture, tmp_path, "long", ("vicon-csv",))["vicon-csv"]
    opts = options_for(sc, (0.0, 10.0, 0.9))
    r = analyze_capture(p, opts, ModelParams())
    assert r.status == "ok" and sc.capture.n_frames == 241
    assert r.uncertainty is not None and 0 < r.uncertainty.sigma_x_cm < 1 and 0 < r.uncertainty.sigma_z_cm < 1


def test_one_second_capture_is_analysed_the_same_every_time(tmp_path):
    """The speed of this analysis is a `puckapp bench` figure (capture_analysis_ms), not a test."""
    sc = synthesize_shot(shot_launch(30.0, 7.0, 1.0, 20.0, 25.0), pre_release_s=0.3, flight_s=0.7, seed=1)
    p = write_formats(sc.capture, tmp_path, "long", ("vicon-csv",))["vicon-csv"]
    opts = options_for(sc, (0.0, 10.0, 0.9))
    params = ModelParams()
    first = analyze_capture(p, opts, params)
    again = [analyze_capture(p, opts, params) for _ in range(3)]
    assert first.status == "ok" and sc.capture.n_frames == 241
    assert all(r.to_json() == first.to_json() for r in again)
