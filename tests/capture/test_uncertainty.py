"""Per-shot uncertainty: marker noise from the capture, the impact ellipse, and its calibration on
synthetic captures with known noise (error / sigma has an RMS between 0.7 and 1.4)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from puckapp.capture.analyze import AnalysisOptions, analyze_loaded
from puckapp.capture.synth import synthesize_shot, write_formats
from puckapp.cli.main import main
from puckapp.physics import ModelParams, launch_from_angles

PARAMS = ModelParams()  # the synthesiser's truth and the analysis share the model: only noise differs
REFERENCE = (-2.0, 1.0, 0.0)
OFFSET = (2.0, 9.0, 0.76)  # target plane at y = 10 m


def _shots(n: int, noise_m: float, seed: int):
    rng = np.random.default_rng(seed)
    for k in range(n):
        hand = 1.0 if k % 2 else -1.0
        launch = launch_from_angles(rng.normal(29, 3), rng.normal(7, 1.5), rng.normal(0, 2),
                                    rng.normal(21, 5), hand * rng.normal(24, 4))
        yield synthesize_shot(launch, params=PARAMS, seed=seed * 1000 + k, flight_s=0.12,
                              noise_m=noise_m, reference_position=REFERENCE)


@pytest.fixture(scope="module")
def normalised_errors():
    """(error / sigma) in x and z, and the estimated marker noise, over 40 shots at 0.5 mm."""
    zx, zz, noise = [], [], []
    for syn in _shots(40, 0.0005, seed=3):
        r = analyze_loaded(syn.capture, AnalysisOptions(target_offset=OFFSET), PARAMS)
        assert r.status == "ok" and r.uncertainty is not None
        truth, _ = syn.truth.at_plane(r.impact.plane_y_m)
        zx.append((r.impact.position_m[0] - truth[0]) * 100 / r.uncertainty.sigma_x_cm)
        zz.append((r.impact.position_m[2] - truth[2]) * 100 / r.uncertainty.sigma_z_cm)
        noise.append(r.uncertainty.marker_noise_mm)
    return np.array(zx), np.array(zz), np.array(noise)


def test_error_over_sigma_has_an_rms_near_one(normalised_errors):
    zx, zz, _ = normalised_errors
    assert 0.7 <= np.sqrt(np.mean(zx**2)) <= 1.4
    assert 0.7 <= np.sqrt(np.mean(zz**2)) <= 1.4


def test_marker_noise_is_estimated_from_the_capture_itself(normalised_errors):
    _, _, noise = normalised_errors
    assert np.mean(noise) == pytest.approx(0.5, rel=0.1)
    for noise_m in (0.0003, 0.001):
        syn = next(_shots(1, noise_m, seed=11))
        r = analyze_loaded(syn.capture, AnalysisOptions(target_offset=OFFSET), PARAMS)
        assert r.uncertainty.marker_noise_mm == pytest.approx(noise_m * 1e3, rel=0.3)


def test_sigma_grows_with_the_noise_and_with_the_distance():
    syn = next(_shots(1, 0.0005, seed=5))
    near = analyze_loaded(syn.capture, AnalysisOptions(target_offset=(2.0, 5.0, 0.76)), PARAMS)
    far = analyze_loaded(syn.capture, AnalysisOptions(target_offset=OFFSET), PARAMS)
    assert far.uncertainty.sigma_z_cm > near.uncertainty.sigma_z_cm
    assert far.uncertainty.sigma_x_cm > near.uncertainty.sigma_x_cm
    quiet = analyze_loaded(next(_shots(1, 0.0001, seed=5)).capture, AnalysisOptions(target_offset=OFFSET),
                           PARAMS)
    assert quiet.uncertainty.sigma_z_cm < 0.5 * far.uncertainty.sigma_z_cm
    assert -1.0 <= far.uncertainty.corr <= 1.0


def test_analyze_json_has_the_impact_ellipse(tmp_path, capsys):
    syn = next(_shots(1, 0.0005, seed=7))
    path = write_formats(syn.capture, tmp_path, "shot", ("vicon-csv",))["vicon-csv"]
    assert main(["analyze", str(path), "--target-offset", ",".join(map(str, OFFSET)), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    imp = out["impact"]
    assert {"sigma_x_cm", "sigma_z_cm", "corr"} <= set(imp)
    assert 0 < imp["sigma_x_cm"] < 1 and 0 < imp["sigma_z_cm"] < 1 and -1 <= imp["corr"] <= 1
    assert out["launch"]["marker_noise_mm"] == pytest.approx(0.5, rel=0.3)
    assert len(out["uncertainty"]["covariance"]) == 11


def test_the_importer_stores_the_ellipse_and_rerun_repropagates_it(tmp_path):
    from puckapp.store import TargetSpec, add_player, create_session, get_shot, open_store
    from puckapp.store.importer import ModelOptions, import_captures, rerun_model

    syn = next(_shots(1, 0.0005, seed=9))
    path = write_formats(syn.capture, tmp_path, "shot", ("vicon-csv",))["vicon-csv"]
    with open_store(tmp_path / "data") as store:
        add_player(store, "Ana", "L")
        s = create_session(store, date="2026-11-14", targets=[TargetSpec("far", OFFSET)])
        [o] = import_captures(store, [path], session_id=s.id, player="Ana", shot_type="wrist", target="far")
        assert o.status == "ok"
        stored = get_shot(store, o.shot_id)
        first = {k: stored.prediction[k] for k in ("sigma_x_cm", "sigma_z_cm", "corr")}
        assert 0 < first["sigma_x_cm"] < 1 and 0 < first["sigma_z_cm"] < 1
        assert rerun_model(store, ModelOptions(magnus=True, magnus_k=0.3), session_id=s.id) == 1
        again = get_shot(store, o.shot_id).prediction
        assert again["sigma_z_cm"] == pytest.approx(first["sigma_z_cm"], rel=0.2)
        assert again["x_cm"] != pytest.approx(stored.prediction["x_cm"], abs=0.05)  # Magnus moved it
        assert get_shot(store, o.shot_id).model_options["magnus_k"] == 0.3
