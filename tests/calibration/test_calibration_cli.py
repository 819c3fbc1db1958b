"""calibrate -> profile stored -> profile list/show/delete, the refusals (exit 2, nothing stored), validate,
and the issue's done criterion on a hold-out session of the synthetic study."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from puckapp.analysis.profile_fit import calibrate, truth_shots
from puckapp.capture.study import groups
from puckapp.cli.main import main
from puckapp.store import TargetSpec, add_player, create_session, open_store
from puckapp.store.importer import import_captures, rerun_model
from puckapp.store.profiles import get_profile, list_profiles

PARAM_KEYS = {"cl_scale", "cd_scale", "cm_scale", "magnus", "magnus_k"}


def run(capsys, *args) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def calibrated(loaded):
    """Session A calibrated through the CLI (JSON), the profile name and the parsed output."""
    import contextlib
    import io

    data, ids, _ = loaded
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["calibrate", "--session", str(ids["A"]), "--name", "rink-2", "--data", str(data),
                   "--json"])
    assert rc == 0
    return json.loads(buf.getvalue())


@pytest.fixture(scope="module")
def reference(study):
    """The study's pseudo-true C_L scale and Magnus k: the same fit on its noise-free data."""
    return calibrate(truth_shots(study.manifest), "cl,magnus", folds=0).parameters


def test_calibrate_json_has_exactly_the_contract_keys(calibrated):
    out = calibrated
    assert {"name", "n_shots", "parameters", "ci95", "mae_before_cm", "mae_after_cm", "cv_mae_cm"} <= set(out)
    assert out["name"] == "rink-2" and out["n_shots"] == 24
    assert set(out["parameters"]) == PARAM_KEYS and set(out["ci95"]) == PARAM_KEYS
    assert out["parameters"]["magnus"] is True
    assert out["ci95"]["cd_scale"] is None  # not fitted by default
    assert out["mae_after_cm"] < out["cv_mae_cm"] < out["mae_before_cm"]


def test_profile_is_stored_and_listed_shown_and_deleted(loaded, calibrated, capsys):
    data, ids, _ = loaded
    rc, out, _ = run(capsys, "profile", "list", "--data", data, "--json")
    assert rc == 0
    listed = {p["name"]: p for p in json.loads(out)}
    assert "rink-2" in listed and listed["rink-2"]["session_ids"] == [ids["A"]]
    assert listed["rink-2"]["parameters"] == calibrated["parameters"]
    rc, out, _ = run(capsys, "profile", "show", "rink-2", "--data", data)
    assert rc == 0 and "C_L scale" in out and "95 % interval" in out and "cross-validated" in out
    rc, out, _ = run(capsys, "profile", "show", "RINK-2", "--data", data, "--json")
    shown = json.loads(out)
    assert shown["fit"]["mae_after_cm"] == pytest.approx(calibrated["mae_after_cm"])
    # A second profile under the same name is refused unless --replace.
    rc, _, err = run(capsys, "calibrate", "--session", ids["A"], "--name", "rink-2", "--data", data)
    assert rc == 2 and "already exists" in err
    # Delete a copy (keep rink-2 for the other tests).
    with open_store(data) as store:
        from puckapp.store.profiles import add_profile

        add_profile(store, "scratch", calibrated["parameters"], fit=calibrated, session_ids=[ids["A"]])
    rc, out, _ = run(capsys, "profile", "delete", "scratch", "--data", data, "--json")
    assert rc == 0 and json.loads(out)["deleted"] == "scratch"
    rc, _, err = run(capsys, "profile", "show", "scratch", "--data", data)
    assert rc == 2 and "no model profile named 'scratch'" in err and "rink-2" in err


def test_profile_maps_to_model_options(loaded, calibrated):
    data, _, _ = loaded
    with open_store(data) as store:
        profile = get_profile(store, "rink-2")
    opts = profile.model_options()
    params = opts.params(1.25)
    p = calibrated["parameters"]
    assert opts.profile == "rink-2" and params.magnus and params.rho == 1.25
    assert params.magnus_k == pytest.approx(p["magnus_k"]) and params.cl_scale == pytest.approx(p["cl_scale"])
    assert type(opts).from_json(opts.to_json()) == opts


def test_validate_json_keys(loaded, capsys):
    data, ids, _ = loaded
    rc, out, _ = run(capsys, "validate", "--session", ids["B"], "--data", data, "--json")
    assert rc == 0
    v = json.loads(out)
    assert {"n", "mae_x_cm", "mae_z_cm", "mae_total_cm", "bias_x_cm"} <= set(v)
    assert set(v["bias_x_cm"]) == {"L", "R"} and v["n"] == 24
    assert all(isinstance(v[k], float) for k in ("mae_x_cm", "mae_z_cm", "mae_total_cm"))
    rc, out, _ = run(capsys, "validate", "--session", ids["B"], "--player", "Ana Lindqvist", "--data", data,
                     "--json")
    one = json.loads(out)
    assert rc == 0 and one["n"] == 6 and one["bias_x_cm"]["R"] is None and one["bias_x_cm"]["L"] is not None
    rc, out, _ = run(capsys, "validate", "--session", ids["B"], "--data", data)
    assert rc == 0 and "Table 3" in out and "Table 4" in out and "left-handed" in out


def _session_with(data, study, session_name: str, keep) -> int:
    """A fresh store in `data` with one session holding only the study captures for which
    keep(player, shot type, target) (the store refuses a capture it already holds)."""
    m = study.manifest
    src = next(s for s in m["sessions"] if s["name"] == session_name)
    targets = [TargetSpec(t["name"], tuple(t["offset"])) for t in m["targets"]]
    with open_store(data) as store:
        for p in m["players"]:
            add_player(store, p["name"], p["hand"])
        s = create_session(store, date=src["date"], air_density=src["air_density"],
                           reference_marker=m["reference_marker"], targets=targets)
        for (player, kind, target), sub in groups(m, src).items():
            if keep(player, kind, target):
                import_captures(store, [Path(study.folder) / sub], session_id=s.id, player=player,
                                shot_type=kind, target=target)
    return s.id


@pytest.mark.parametrize("keep,fit,code_text", [
    (lambda p, k, t: p in ("Ana Lindqvist", "Chloe Dubois"), "cl,magnus", "left- and right-handed"),
    (lambda p, k, t: t == "near", "cl,cd,magnus", "two distances"),
    (lambda p, k, t: k == "slap" and t == "far", "cl", "only 4 usable shot(s)"),
], ids=["magnus-one-hand", "cd-one-distance", "too-few-shots"])
def test_refusals_exit_2_and_store_nothing(tmp_path, study, capsys, keep, fit, code_text):
    data = tmp_path / "store"
    sid = _session_with(data, study, "A", keep)
    rc, out, err = run(capsys, "calibrate", "--session", sid, "--name", "refused", "--fit", fit,
                       "--data", data, "--json")
    assert rc == 2 and out == ""
    assert err.startswith("puckapp: error: ") and code_text in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    with open_store(data) as store:
        assert list_profiles(store) == []


def test_bad_fit_list_is_a_usage_error(loaded, capsys):
    data, ids, _ = loaded
    rc, _, err = run(capsys, "calibrate", "--session", ids["A"], "--name", "x", "--fit", "cl,lift",
                     "--data", data)
    assert rc == 2 and "comma list" in err


def test_calibrating_on_a_brings_the_hold_out_session_within_its_targets(loaded, calibrated, reference, capsys):
    """The issue's done criterion, judged on session B, which the fit did not see, of the default study.

    Truth: puckapp.capture.truth, with its own coefficient shapes, 1.25 x lift, 1.10 x drag,
    0.90 x pitch moment and a Magnus force. Its "true scales" are the pseudo-true parameters: what the
    same fit converges to on noise-free data (the true launch states and the true positions) of both
    sessions; a truth with its own shapes has no other exact scale (docs/physics.md).

    Interval coverage is a rate: a right 95 % interval misses 1 study in 20, so one study cannot
    check it without choosing the seed (this one's k interval misses, by 0.0002).
    `puckapp study coverage --seeds 40` measures it (C_L 38 of 40, k 36 of 40; docs/physics.md).
    Here the intervals' scale is checked on the default seed: each pseudo-true value within 1.5
    half-widths of the estimate, about 3 standard errors, which a right interval misses with a
    probability of about 0.5 % (it held on 39 of those 40 seeds); intervals too narrow by half
    would miss it on a typical seed.
    """
    data, ids, _ = loaded
    rc, out, _ = run(capsys, "validate", "--session", ids["B"], "--data", data, "--json")
    before = json.loads(out)
    with open_store(data) as store:
        profile = get_profile(store, "rink-2")
        assert rerun_model(store, profile.model_options(), session_id=ids["B"]) == 24
    rc, out, _ = run(capsys, "validate", "--session", ids["B"], "--data", data, "--json")
    after = json.loads(out)
    assert after["models"] == ["rink-2"]
    assert after["mae_total_cm"] <= 0.30 * before["mae_total_cm"]
    assert abs(after["bias_x_cm"]["L"]) < 0.3 and abs(after["bias_x_cm"]["R"]) < 0.3
    # The thesis's pattern before: left-handed shots predicted to the right, right-handed to the left.
    assert before["bias_x_cm"]["L"] > 0.5 and before["bias_x_cm"]["R"] < -0.5
    for key in ("cl_scale", "magnus_k"):
        lo, hi = calibrated["ci95"][key]
        est, half = calibrated["parameters"][key], 0.5 * (hi - lo)
        assert lo < est < hi and 0 < half < 0.1 * est
        assert abs(reference[key] - est) <= 1.5 * half, (key, lo, reference[key], hi)


def test_the_coverage_tool_judges_the_calibration_puckapp_stores(study, calibrated, loaded, reference, capsys):
    """`puckapp study coverage` runs this per seed: the same analysis and fit as import + calibrate,
    the same hold-out MAE and biases as validate after rerun."""
    from puckapp.analysis.coverage import CoverageSummary, study_trial
    from puckapp.cli.study_coverage import trial_line

    trial = study_trial(study.folder, study.manifest, "cl,magnus", seed=study.manifest["seed"], reference=reference)
    assert trial.n_calibration == calibrated["n_shots"] == 24 and trial.n_holdout == 24
    for key in ("cl_scale", "magnus_k"):
        assert trial.parameters[key] == pytest.approx(calibrated["parameters"][key], rel=1e-6)
        assert trial.ci95[key] == pytest.approx(tuple(calibrated["ci95"][key]), rel=1e-6)
    assert trial.reference == {k: reference[k] for k in ("cl_scale", "magnus_k")}
    data, ids, _ = loaded
    rc, out, _ = run(capsys, "validate", "--session", ids["B"], "--data", data, "--json")
    v = json.loads(out)  # after the rerun with the profile (the test above), or before it
    expect = trial.mae_after_cm if v["models"] == ["rink-2"] else trial.mae_before_cm
    assert v["mae_total_cm"] == pytest.approx(expect, rel=1e-4)  # single flights there, one batch here
    summary = CoverageSummary((trial,)).to_json()
    assert summary["coverage"]["cl_scale"]["trials"] == 1 and summary["n_refused"] == 0
    line = trial_line(trial)
    assert f"seed {study.manifest['seed']}" in line and ("covered" in line or "MISSED" in line)
