"""The model's own sensitivity study reproduces the thesis's calibration targets (Tables 5-6)."""

from __future__ import annotations

import json

import pytest

from puckapp.analysis.magnus_default import fit_magnus_k
from puckapp.analysis.sensitivity import run_sensitivity
from puckapp.cli.main import main
from puckapp.physics.model import DEFAULT_MAGNUS_K


def within(value, target, tol=0.25):
    return abs(value - target) <= tol * abs(target)


@pytest.fixture(scope="module")
def near():
    return {c.condition: c for c in run_sensitivity(222, 6.0).changes}


@pytest.fixture(scope="module")
def far():
    return {c.condition: c for c in run_sensitivity(120, 10.0).changes}


def test_table5_no_forces_and_lift_at_6m(near):
    assert within(near["No forces"].mean_dz_cm, 5.308)
    assert within(near["C_L +10%"].mean_dz_cm, -0.586)
    assert within(near["C_L -10%"].mean_dz_cm, 0.568)
    assert near["C_L +10%"].p_z < 0.001


def test_table5_drag_at_6m(near):
    # Thesis: +0.040 and -0.059 cm; the target band is 0.04-0.06 cm either way, +/-25 %.
    assert 0.03 <= near["C_D +10%"].mean_dz_cm <= 0.075
    assert -0.075 <= near["C_D -10%"].mean_dz_cm <= -0.03


def test_table6_lift_at_10m(far):
    assert within(far["C_L +10%"].mean_dz_cm, -1.790)
    assert within(far["C_L -10%"].mean_dz_cm, 1.647)


def test_worst_case_is_the_largest_change(near):
    worst = near["Worst case (C_L +10, C_D -10, C_M -10)"]
    assert within(worst.mean_dz_cm, -0.625)
    assert abs(worst.mean_dz_cm) > abs(near["C_L +10%"].mean_dz_cm)


@pytest.fixture(scope="module")
def magnus_fit():
    return fit_magnus_k()


def test_default_magnus_coefficient_is_the_documented_fit(magnus_fit):
    # Baseline: the thesis's eq. 1 as written (it precesses 1.74x too fast, so it drifted further
    # sideways than puckapp's no-Magnus flight does).
    fit = magnus_fit
    assert fit.baseline == "thesis-eq1"
    assert fit.k == pytest.approx(DEFAULT_MAGNUS_K, abs=0.01)
    assert 0.02 < fit.k_se < 0.06
    assert fit.shift_cm("L") < 0 < fit.shift_cm("R")
    # The thesis's model drifted the same way as puckapp's (left-handed to the right), but further.
    assert fit.baseline_drift_cm["L"] > 0.1 and fit.baseline_drift_cm["R"] < -0.1
    # With the symmetric offset the fit reproduces the thesis's per-hand bias E - M.
    assert fit.predicted_bias_cm("L") == pytest.approx(1.46, abs=0.01)
    assert fit.predicted_bias_cm("R") == pytest.approx(-1.78, abs=0.01)


def test_magnus_k_against_a_non_precessing_baseline_is_larger(magnus_fit):
    # Counting puckapp's own precession drift as part of what Magnus must undo gives ~0.26
    # (docs/physics.md): the baseline moves k by more than its 1-sigma.
    fit = fit_magnus_k(baseline="no-precession")
    assert fit.k == pytest.approx(0.26, abs=0.01)
    assert fit.baseline_drift_cm["L"] < -0.3 and fit.baseline_drift_cm["R"] > 0.3
    assert fit.k - magnus_fit.k > fit.k_se


def test_sensitivity_cli_json(capsys):
    assert main(["sensitivity", "--shots", "30", "--distance", "6", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    names = [c["condition"] for c in out["conditions"]]
    assert names[0] == "No forces" and len(names) == 8
    assert out["n_reached"] <= 30 and out["distance_m"] == 6.0
    assert {"mean_dz_cm", "sd_dz_cm", "t_z", "p_z", "mean_dx_cm", "t_x", "p_x"} <= set(out["conditions"][1])
