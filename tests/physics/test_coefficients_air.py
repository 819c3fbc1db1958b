"""Coefficient tables (symmetry, smoothness, CSV validation) and the air density."""

from __future__ import annotations

import numpy as np
import pytest

from puckapp.errors import PuckappError
from puckapp.physics import air_density, default_table, load_table_csv


def test_thesis_air_density():
    assert air_density(0.23, 40.8, 101325) == pytest.approx(1.29, abs=0.005)


def test_cipm_reference_value():
    # 20 degC, 50 % RH, 101325 Pa: 1.1992 kg/m^3 (CIPM-2007 worked values).
    assert air_density(20.0, 50.0, 101325) == pytest.approx(1.1992, abs=5e-4)
    assert air_density(20.0, 90.0, 101325) < air_density(20.0, 10.0, 101325)


@pytest.mark.parametrize("args", [(0.23, 140, 101325), (0.23, 40, 1013.25), (float("nan"), 40, 101325)])
def test_air_density_rejects_wrong_units(args):
    with pytest.raises(PuckappError):
        air_density(*args)


def test_default_table_symmetries_and_smoothness():
    t = default_table()
    a = np.linspace(0.5, 89.5, 179)
    cd_p, cl_p, cm_p = t.evaluate(a)
    cd_m, cl_m, cm_m = t.evaluate(-a)
    assert np.allclose(cd_p, cd_m) and np.allclose(cl_p, -cl_m) and np.allclose(cm_p, -cm_m)
    # Face-on: lift and moment vanish, drag is a smooth maximum (no kink when alpha folds at 90).
    cd90, cl90, cm90 = t.evaluate(np.array([90.0]))
    assert cl90[0] == pytest.approx(0.0, abs=1e-12) and cm90[0] == pytest.approx(0.0, abs=1e-12)
    h = 1e-4
    for at in (0.0, 90.0):
        left = (np.array(t.evaluate(at)) - np.array(t.evaluate(at - h))) / h
        right = (np.array(t.evaluate(at + h)) - np.array(t.evaluate(at))) / h
        assert np.allclose(left, right, atol=1e-3), at
    # Physically shaped: drag grows from rim-on to face-on, lift peaks between, moment destabilising.
    assert np.all(np.diff(cd_p) > 0)
    peak = a[np.argmax(cl_p)]
    assert 25 < peak < 55 and np.all(cm_p > 0)
    # Scalar evaluation is the same polynomial.
    for x in (-100.0, -37.2, 0.0, 12.5, 89.99, 95.0):
        assert np.allclose(t.evaluate_scalar(x), np.array(t.evaluate(x)).ravel())


def write(tmp_path, text):
    p = tmp_path / "coeff.csv"
    p.write_text(text)
    return p


def test_user_table_loads(tmp_path):
    t = load_table_csv(write(tmp_path, "alpha_deg,cd,cl,cm\n0,0.3,0,0\n30,0.5,0.3,0.05\n60,0.8,0.2,0.04\n90,1.0,0,0\n"))
    assert t.evaluate_scalar(30.0) == pytest.approx((0.5, 0.3, 0.05))


@pytest.mark.parametrize("text,needle", [
    ("", "empty"),
    ("alpha,cd,cl\n0,1,0\n", "missing"),
    ("alpha_deg,cd,cl,cm\n0,0.3,0,0\n10,x,0.1,0\n90,1,0,0\n", "row 3"),
    ("alpha_deg,cd,cl,cm\n0,0.3,0,0\n50,0.5,0.1,0.01\n40,0.6,0.1,0.01\n", "increase"),
    ("alpha_deg,cd,cl,cm\n0,0.3,0.1,0\n45,0.5,0.2,0.01\n90,1,0,0\n", "0 at alpha 0"),
    ("alpha_deg,cd,cl,cm\n0,-0.3,0,0\n45,0.5,0.2,0.01\n90,1,0,0\n", "positive"),
    ("alpha_deg,cd,cl,cm\n0,0.3,0,0\n", "at least 3"),
])
def test_bad_tables_name_the_file_and_the_problem(tmp_path, text, needle):
    p = write(tmp_path, text)
    with pytest.raises(PuckappError) as err:
        load_table_csv(p)
    msg = str(err.value)
    assert str(p) in msg and needle in msg and "\n" not in msg


def test_missing_table_file(tmp_path):
    with pytest.raises(PuckappError, match="not found"):
        load_table_csv(tmp_path / "nope.csv")
