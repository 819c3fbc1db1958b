"""Calibration numerics: each refusal, and what a fit on exact data recovers (puckapp.analysis.profile_fit)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from puckapp.analysis.profile_fit import (MIN_SHOTS, CalibrationRefused, _identifiability, calibrate,
                                        check_design, model_errors, truth_shots)
from puckapp.physics import ModelParams


@pytest.fixture(scope="module")
def exact(study):
    return truth_shots(study.manifest, ["A"])


def _refused(shots, fit, code):
    with pytest.raises(CalibrationRefused) as err:
        calibrate(shots, fit, folds=0)
    assert err.value.code == code
    return str(err.value)


def test_fewer_than_ten_usable_shots_is_refused(exact):
    msg = _refused(exact[:MIN_SHOTS - 1], "cl", "too_few_shots")
    assert "9 usable shot(s)" in msg and "at least 10" in msg


def test_magnus_from_one_handedness_is_refused(exact):
    left = [s for s in exact if s.hand == "L"]
    assert len(left) >= MIN_SHOTS
    msg = _refused(left, "cl,magnus", "magnus_one_hand")
    assert "left- and right-handed" in msg and "0 right" in msg and "--fit cl" in msg
    # Lift alone is fine from one hand.
    check_design(left, ("cl",))


def test_drag_from_one_distance_is_refused(exact):
    near = [s for s in exact if s.target == "near"]
    assert len(near) >= MIN_SHOTS
    msg = _refused(near, "cl,cd,magnus", "cd_one_distance")
    assert "two distances" in msg and "--fit cl,magnus" in msg
    check_design(exact, ("cl", "cd", "magnus"))  # near and far together are fine


def test_a_parameter_without_effect_is_refused():
    rng = np.random.default_rng(0)
    jac = np.column_stack([rng.normal(size=40), np.zeros(40)])
    with pytest.raises(CalibrationRefused) as err:
        _identifiability(jac, ("cl", "magnus"))
    assert err.value.code == "not_identifiable" and "Magnus k" in str(err.value)
    assert "does not move" in str(err.value)


def test_a_rank_deficient_or_ill_conditioned_jacobian_is_refused():
    rng = np.random.default_rng(1)
    col = rng.normal(size=40)
    with pytest.raises(CalibrationRefused) as err:
        _identifiability(np.column_stack([col, 2.0 * col]), ("cl", "cd"))
    assert err.value.code == "ill_conditioned" and "C_L scale and C_D scale" in str(err.value)
    with pytest.raises(CalibrationRefused) as err:
        _identifiability(np.column_stack([col, col + 1e-4 * rng.normal(size=40)]), ("cl", "magnus"))
    assert err.value.code == "ill_conditioned"
    assert _identifiability(rng.normal(size=(40, 2)), ("cl", "magnus")) < 10


def test_a_parameter_the_shots_say_too_little_about_is_refused(exact):
    # Two distances, but only three far shots and 1 cm of measurement noise: C_D's interval would be
    # wider than any plausible drag scale.
    rng = np.random.default_rng(0)
    pick = [s for s in exact if s.target == "near"] + [s for s in exact if s.target == "far"][:3]
    noisy = [replace(s, measured=(s.measured[0] + rng.normal(0, 0.01), s.measured[1],
                                  s.measured[2] + rng.normal(0, 0.01))) for s in pick]
    msg = _refused(noisy, "cl,cd", "not_identifiable")
    assert "C_D scale" in msg and "95 % interval would be" in msg


def test_a_fit_that_does_not_converge_is_refused(exact):
    # Measured positions 1.5 m too high (a wrong target height, say): no lift scale within its bounds
    # explains that, and the fit is refused rather than stored.
    wrong = [replace(s, measured=(s.measured[0], s.measured[1], s.measured[2] + 1.5)) for s in exact]
    msg = _refused(wrong, "cl", "no_convergence")
    assert "did not converge" in msg and "C_L scale" in msg


def test_exact_data_recovers_the_truth_within_its_shape_difference(exact, study):
    res = calibrate(exact, "cl,magnus", folds=0)
    eq = study.manifest["equivalent_parameters"]
    # The truth's curves are not the table's times a constant, so the best scales differ from the
    # first-order equivalents by a few per cent (docs/physics.md, "what a true scale means").
    assert res.parameters["cl_scale"] == pytest.approx(eq["cl_scale"], rel=0.04)
    assert res.parameters["magnus_k"] == pytest.approx(eq["magnus_k"], rel=0.08)
    assert res.mae_after_cm < 0.3 * res.mae_before_cm
    d, ok = model_errors(exact, lambda rho: res.model_params(ModelParams(rho=rho)))
    assert ok.all() and np.mean(np.hypot(d[:, 0], d[:, 1])) == pytest.approx(res.mae_after_cm, rel=1e-6)


def test_result_json_has_the_contract_keys(exact):
    res = calibrate(exact, "cl,magnus", name="exact", folds=5)
    j = res.to_json()
    keys = {"cl_scale", "cd_scale", "cm_scale", "magnus", "magnus_k"}
    assert {"name", "n_shots", "parameters", "ci95", "mae_before_cm", "mae_after_cm", "cv_mae_cm"} <= set(j)
    assert set(j["parameters"]) == keys and set(j["ci95"]) == keys
    assert j["name"] == "exact" and j["n_shots"] == len(exact)
    assert j["parameters"]["magnus"] is True and j["parameters"]["cd_scale"] == 1.0
    assert j["ci95"]["cd_scale"] is None and j["ci95"]["magnus"] is None
    lo, hi = j["ci95"]["cl_scale"]
    assert lo < j["parameters"]["cl_scale"] < hi
    assert j["mae_after_cm"] < j["cv_mae_cm"] < j["mae_before_cm"]
