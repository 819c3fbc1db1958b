"""`puckapp fmu build --profile NAME`: the model profile's parameters become the FMU's start values,
and a host that sets nothing flies the calibrated model (checked in fmpy against the default build)."""

from __future__ import annotations

import numpy as np

from puckapp.cli.main import main
from puckapp.physics import ModelParams, Stop, launch_from_angles, simulate
from puckapp.store import open_store
from puckapp.store.profiles import add_profile, list_profiles

PROFILE = {"cl_scale": 1.23, "cd_scale": 1.05, "cm_scale": 0.95, "magnus": True, "magnus_k": 0.2}
KEYS = ("cl_scale", "cd_scale", "cm_scale", "magnus", "magnus_k")


def _start(md) -> dict:
    out = {}
    for v in md.modelVariables:
        if v.causality == "parameter":
            out[v.name] = (v.start in ("true", True)) if v.type == "Boolean" else float(v.start)
    return out


def _final(fmu, t: float = 0.3) -> np.ndarray:
    from fmpy import simulate_fmu

    last = simulate_fmu(str(fmu), stop_time=t, output_interval=0.001)[-1]
    return np.array([last["x"], last["y"], last["z"]])


def test_the_profile_is_baked_into_the_start_values_and_the_flight(fmu_path, tmp_path, capsys):
    from fmpy import read_model_description

    data = tmp_path / "data"
    with open_store(data) as store:
        add_profile(store, "rink", PROFILE, session_ids=[1], n_shots=24)
    out = tmp_path / "Rink.fmu"
    assert main(["fmu", "build", "--profile", "rink", "--data", str(data), "--out", str(out)]) == 0
    assert "start values from model profile 'rink'" in capsys.readouterr().out
    md, base = read_model_description(str(out)), read_model_description(str(fmu_path))
    got, default = _start(md), _start(base)
    assert {k: got[k] for k in KEYS} == PROFILE and md.guid != base.guid
    assert {k: v for k, v in got.items() if k not in KEYS} == {k: v for k, v in default.items() if k not in KEYS}
    assert default["magnus"] is False and default["cl_scale"] == 1.0
    # the (native) model description names the profile, its fit date and its parameters
    with open_store(data) as store:
        fitted = list_profiles(store)[0].created_at
    assert f"model profile 'rink', fitted {fitted}" in md.description
    assert all(f"{k} {PROFILE[k]}" in md.description for k in KEYS)

    # The model itself, not only the XML: both FMUs against puckapp's own flight of the same launch.
    launch = launch_from_angles(got["speed"], got["elevation"], got["azimuth"], got["aoa"], got["spin"],
                                (got["x0"], got["y0"], got["z0"]))
    common = ModelParams(rho=got["rho"])
    want = {name: np.array(simulate(launch, common.with_(**params), Stop(time=0.3)).position)
            for name, params in (("profile", PROFILE), ("default", {k: default[k] for k in KEYS}))}
    flown = {"profile": _final(out), "default": _final(fmu_path)}
    for name in want:
        assert np.max(np.abs(flown[name] - want[name])) < 1e-6, name
    # the calibration moves the puck: the Magnus force sideways, the extra lift up
    dx, _, dz = flown["profile"] - flown["default"]
    assert abs(dx) > 2e-3 and dz > 2e-3


def test_an_unknown_profile_builds_nothing(tmp_path, capsys):
    data = tmp_path / "data"
    with open_store(data) as store:
        add_profile(store, "rink", PROFILE)
    out = tmp_path / "X.fmu"
    assert main(["fmu", "build", "--profile", "nosuch", "--data", str(data), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("puckapp: error: no model profile named 'nosuch'; known: rink") and len(err.splitlines()) == 1
    assert not out.exists()
