"""The build: deterministic GUID and bytes, start-value overrides baked in, import renaming, and the
ready-made examples (puck_wind.ssp in fmpy and libcosim, the OSP system structure in libcosim)."""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import Driver, reference
from puckapp.errors import PuckappError


def _guid(path: Path) -> str:
    from fmpy import read_model_description

    return read_model_description(str(path)).guid


def test_the_same_sources_and_parameters_give_the_same_fmu(fmu_path, tmp_path):
    from puckapp.cli.fmu_cmd import build_fmu

    again = build_fmu(tmp_path / "again.fmu")
    assert _guid(again) == _guid(fmu_path)
    assert again.read_bytes() == fmu_path.read_bytes()  # reproducible, not only the GUID
    from fmu_helpers import has_compiler

    other = build_fmu(tmp_path / "stock.fmu", wrapper="pythonfmu")
    assert (_guid(other) != _guid(fmu_path)) == has_compiler()  # another binary is another FMU


def test_start_value_overrides_are_baked_in_and_change_the_guid(fmu_path, tmp_path):
    from fmpy import read_model_description, simulate_fmu

    from puckapp.cli.fmu_cmd import build_fmu

    start = {"speed": 35.0, "magnus": True, "cd_scale": 1.1, "magnus_k": 0.3}
    fmu = build_fmu(tmp_path / "profile.fmu", start_values=start)
    assert _guid(fmu) not in (_guid(fmu_path), _guid(build_fmu(tmp_path / "p2.fmu", start_values={"speed": 36.0})))
    assert _guid(build_fmu(tmp_path / "p3.fmu", start_values=dict(reversed(start.items())))) == _guid(fmu)
    md = read_model_description(str(fmu))
    v = {x.name: x for x in md.modelVariables}
    assert float(v["speed"].start) == 35.0 and v["magnus"].start in ("true", True)
    assert float(v["magnus_k"].start) == 0.3
    # a host that sets nothing runs the baked-in values (the model itself, not only the XML)
    last = simulate_fmu(str(fmu), stop_time=0.3, output_interval=0.001)[-1]
    from puckapp.physics import ModelParams, Puck, Stop, launch_from_angles, simulate

    launch = launch_from_angles(35.0, 7.0, 0.0, 20.0, 25.0, (0.0, 0.0, 0.0127))
    pos = {k: np.array(simulate(launch, ModelParams(puck=Puck(), magnus=True, magnus_k=k, cd_scale=1.1),
                                Stop(time=0.3)).position) for k in (0.21, 0.3)}
    got = np.array([last["x"], last["y"], last["z"]])
    assert np.max(np.abs(got - pos[0.3])) < 1e-6  # as baked in
    assert abs(got[0] - pos[0.21][0]) > 1e-3  # and not simulate's default magnus_k
    # a faster shot flies longer: the default experiment follows the baked-in shot to the ice
    assert float(md.defaultExperiment.stopTime) >= 1.1


@pytest.mark.parametrize("bad, why", [({"warp": 1.0}, "unknown start value"), ({"mass": -1.0}, "mass"),
                                      ({"speed": math.inf}, "speed"), ({"aoa": "high"}, "aoa")])
def test_invalid_start_values_fail_the_build(tmp_path, bad, why):
    from puckapp.cli.fmu_cmd import build_fmu

    with pytest.raises(PuckappError, match=why):
        build_fmu(tmp_path / "bad.fmu", start_values=bad)
    assert not (tmp_path / "bad.fmu").exists()


def test_rewrite_imports_renames_only_import_statements():
    from puckapp.cli.fmu_build import rewrite_imports

    src = ('"""puckapp docs mention puckapp.physics."""\n'
           "from puckapp.physics.model import (A,\n    B)\n"
           "from puckapp import errors\n"
           "from . import sibling\n"
           "import puckapp.physics.dynamics as dyn\n"
           "def f():\n    from puckapp.errors import PuckappError\n    return 'puckapp'\n")
    out = rewrite_imports(src, {"puckapp": "pf_1.puckapp"})
    assert "from pf_1.puckapp.physics.model import (A," in out
    assert "from pf_1.puckapp import errors" in out and "from . import sibling" in out
    assert "import pf_1.puckapp.physics.dynamics as dyn" in out
    assert "    from pf_1.puckapp.errors import PuckappError" in out
    assert out.startswith('"""puckapp docs mention puckapp.physics."""') and "return 'puckapp'" in out
    with pytest.raises(PuckappError, match="without `as`"):
        rewrite_imports("import puckapp.physics\n", {"puckapp": "x.puckapp"})


@pytest.fixture(scope="module")
def examples(tmp_path_factory) -> Path:
    from puckapp.cli.main import main

    folder = tmp_path_factory.mktemp("examples")
    assert main(["fmu", "examples", "--dir", str(folder)]) == 0
    return folder


def _wind(t: float) -> tuple[float, float, float]:
    """WindSource's default wind (fmu/examples/WindSource.py): -4 m/s, a -6 m/s gust 0.2-0.7 s."""
    s = (t - 0.2) / 0.5
    return 0.0, -4.0 + (-3.0 * (1 - math.cos(2 * math.pi * s)) if 0 < s < 1 else 0.0), 0.0


def _direct_run(fmu: Path, tmp: Path, n: int, wind_for_step, start=None) -> dict:
    """PuckFlight alone, each 1 ms step's wind input set by hand: what a connection should do."""
    from fmpy import extract

    d = Driver(Path(extract(str(fmu), unzipdir=str(tmp / "direct"))), start=start)
    for k in range(n):
        for axis, w in zip("xyz", wind_for_step(k)):
            d.set(f"wind_{axis}", w)
        d.step(0.001)
    out = {n: d.get(n) for n in ("x", "y", "z", "distance", "wind_y")}
    d.close()
    return out


def test_the_ssp_validates_and_runs_in_fmpy_as_the_connections_say(examples, tmp_path):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    ssp = examples / "puck_wind.ssp"
    with zipfile.ZipFile(ssp) as zf:
        assert sorted(zf.namelist()) == ["SystemStructure.ssd", "resources/PuckFlight.fmu",
                                         "resources/WindSource.fmu"]
        zf.extract("resources/PuckFlight.fmu", tmp_path)
    ssd = read_ssd(str(ssp), validate=True)  # against the SSP 1.0 schema
    assert {c.name for c in ssd.system.elements} == {"puck", "wind"}
    rows = simulate_ssp(str(ssp), stop_time=0.3, step_size=0.001)
    last = rows[-1]
    n = len(rows)
    # fmpy sets each input before the step from the previous step's outputs (0 before the first)
    direct = _direct_run(tmp_path / "resources" / "PuckFlight.fmu", tmp_path, n,
                         lambda k: (0.0, 0.0, 0.0) if k == 0 else _wind(round(k * 0.001, 9)))
    for name in ("x", "y", "z", "distance"):
        assert abs(last[f"puck.{name}"] - direct[name]) < 1e-9
    calm, _, _ = reference({}, t=n * 0.001)
    assert last["puck.y"] < calm.position[1] - 0.05  # the head wind and its gust slow the shot


def _libcosim_run(ex, stop_ns: int):
    from libcosimpy.CosimObserver import CosimObserver

    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.simulate_until(stop_ns)
    puck = ex.slave_index_from_instance_name("puck")
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(puck)}
    return dict(zip(("x", "y", "z", "distance", "wind_y"),
                    obs.last_real_values(puck, [vr[n] for n in ("x", "y", "z", "distance", "wind_y")])))


def test_the_ssp_and_the_osp_system_structure_run_in_libcosim(examples, tmp_path):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    ssp = _libcosim_run(CosimExecution.from_ssp_file(str(examples / "puck_wind.ssp"), step_size=1_000_000),
                        300_000_000)
    osp = _libcosim_run(CosimExecution.from_osp_config_file(str(examples / "osp")), 300_000_000)
    fmu = examples / "osp" / "PuckFlight.fmu"
    # libcosim passes the outputs at the start of each step, the initial ones included
    direct = _direct_run(fmu, tmp_path, 300, lambda k: _wind(round(k * 0.001, 9)))
    for name in ("x", "y", "z", "distance"):
        assert abs(ssp[name] - direct[name]) < 1e-9
    magnus = _direct_run(fmu, tmp_path / "m", 300, lambda k: _wind(round(k * 0.001, 9)), start={"magnus": True})
    for name in ("x", "y", "z", "distance"):  # the OSP file also switches Magnus on
        assert abs(osp[name] - magnus[name]) < 1e-9
    assert osp["x"] < ssp["x"] - 0.01  # Magnus pushes a counter-clockwise puck to the left


def test_without_a_c_compiler_the_build_falls_back_to_pythonfmus_binary_and_says_so(tmp_path, monkeypatch):
    from puckapp.cli import fmu_build

    from puckapp.cli import fmu_native

    monkeypatch.setattr(fmu_build, "_compiler", lambda: None)
    monkeypatch.setattr(fmu_native, "_zig", lambda: None)
    monkeypatch.setattr(fmu_build, "_COMPILED", {})
    info = fmu_build.build(fmu_build.PUCKFLIGHT, tmp_path / "auto.fmu")
    assert info.wrapper == "pythonfmu" and "no C compiler" in " ".join(info.notes)
    with pytest.raises(PuckappError, match="no C compiler"):
        fmu_build.build(fmu_build.PUCKFLIGHT, tmp_path / "own.fmu", wrapper="puckapp")
    assert not (tmp_path / "own.fmu").exists()
