"""The model-parameter spec (puckapp.physics.params) is the one list: everything else agrees with it."""

from __future__ import annotations

import dataclasses

import pytest

from puckapp.errors import PuckappError
from puckapp.physics import ModelParams, Puck
from puckapp.physics import params as P
from puckapp.physics.cosim import CosimSetup


def test_model_params_defaults_are_the_specs():
    mp = ModelParams()
    for name, p in P.PARAMETERS.items():
        if p.group == P.PUCK:
            assert getattr(Puck(), name) == p.default, name
        else:
            assert getattr(mp, name) == p.default, name
    scalar = {f.name for f in dataclasses.fields(ModelParams)} - {"puck", "coefficients", "wind", "gravity"}
    assert scalar <= set(P.PARAMETERS), scalar - set(P.PARAMETERS)


def test_cosim_setup_fields_are_the_cosim_parameters_with_their_defaults():
    fields = {f.name: f.default for f in dataclasses.fields(CosimSetup)}
    assert set(fields) == set(P.cosim_parameters())
    for name, p in P.cosim_parameters().items():
        assert fields[name] == p.default, name


def test_profiles_calibration_model_options_and_export_derive_from_the_spec():
    from puckapp.analysis import profile_fit
    from puckapp.report.export import COLUMN_NAMES
    from puckapp.store.importer import MODEL_OPTION_KEYS, ModelOptions
    from puckapp.store.profiles import PARAMETER_KEYS

    assert PARAMETER_KEYS == P.PROFILE_KEYS == ("cl_scale", "cd_scale", "cm_scale", "magnus", "magnus_k")
    assert profile_fit.FIT_NAMES == ("cl", "cd", "cm", "magnus")
    assert profile_fit.PARAM_KEYS["magnus"] == "magnus_k" and profile_fit.BOUNDS["cl"] == (0.2, 3.0)
    opts = {f.name: f.default for f in dataclasses.fields(ModelOptions)}
    for k in MODEL_OPTION_KEYS:
        assert k in opts and (opts[k] == P.spec(k).default or (k == "magnus_k" and opts[k] is None)), k
        assert f"model_{k}" in COLUMN_NAMES, k
    # a profile's parameters become the options and the ModelParams they stand for
    o = ModelOptions.from_profile("Rink 2", {"cl_scale": 1.2, "cd_scale": 1.0, "cm_scale": 1.0,
                                             "magnus": True, "magnus_k": 0.2})
    mp = o.params(1.2)
    assert (mp.cl_scale, mp.magnus, mp.magnus_k, mp.rho) == (1.2, True, 0.2, 1.2)
    assert ModelOptions.from_json(o.to_json()) == o


def test_tui_and_calibrate_tables_list_the_fittable_parameters():
    from puckapp.tui.components.calibration import PARAMETERS as TUI_PARAMETERS

    assert TUI_PARAMETERS == tuple((p.name, p.label) for p in P.FITTABLE)
    assert [n for n, _ in TUI_PARAMETERS] == ["cl_scale", "cd_scale", "cm_scale", "magnus_k"]


@pytest.mark.parametrize("name, value, message", [
    ("rho", 0.0, "rho must be within (0, 5] kg/m3, got 0.0"),
    ("cl_scale", -1.0, "cl_scale must be a finite number >= 0, got -1.0"),
    ("magnus", 1, "magnus must be true or false, got 1"),
    ("cd_scale", float("nan"), "cd_scale must be a finite number >= 0, got nan"),
    ("elevation", 90.0, "elevation must be within (-90, 90) deg, got 90.0"),
])
def test_check_refuses_a_value_out_of_range_naming_the_range(name, value, message):
    with pytest.raises(PuckappError) as info:
        P.spec(name).check(value)
    assert str(info.value) == message


def test_check_accepts_bounds_that_are_closed_and_returns_the_type():
    assert P.spec("rho").check(5) == 5.0 and isinstance(P.spec("rho").check(5), float)
    assert P.spec("aoa").check(-90.0) == -90.0
    assert P.spec("magnus").check(True) is True
    with pytest.raises(PuckappError, match="unknown model parameter 'lift'"):
        P.spec("lift")
    with pytest.raises(PuckappError, match="profile parameters lack magnus_k"):
        P.check_values({"cl_scale": 1, "cd_scale": 1, "cm_scale": 1, "magnus": False}, P.PROFILE_KEYS,
                       "profile parameter")


def test_scale_options_map_onto_the_scale_parameters():
    assert P.scale_values({"CL": 1.1, "cm": 0.9}) == {"cl_scale": 1.1, "cd_scale": 1.0, "cm_scale": 0.9}
    assert P.scale_values(None) == {"cl_scale": 1.0, "cd_scale": 1.0, "cm_scale": 1.0}
