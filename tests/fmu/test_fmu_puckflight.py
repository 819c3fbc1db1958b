"""PuckFlight.fmu: model description, agreement with `puckapp simulate`, stepping, wind, state, errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import zipfile

import numpy as np
import pytest


from puckapp.physics import (ModelParams, Puck, Stop, advance_state, initial_state, launch_from_angles,
                             observables, simulate)

OUTPUTS = ("x", "y", "z", "vx", "vy", "vz", "q0", "q1", "q2", "q3", "wx", "wy", "wz", "speed_out",
           "alpha")
PARAMS = ("x0", "y0", "z0", "speed", "elevation", "azimuth", "aoa", "spin", "rho", "mass", "radius",
          "thickness", "aero", "magnus", "cl_scale", "cd_scale", "cm_scale", "max_step")

CASES = {
    "default": {},
    "no_aero": {"aero": False},
    "magnus": {"magnus": True},
    "other_launch_magnus": {"speed": 22.0, "elevation": 14.0, "azimuth": -6.0, "aoa": -8.0,
                            "spin": -31.0, "x0": 0.4, "y0": 1.0, "z0": 0.3, "magnus": True},
    "heavy_thin_air_scaled": {"speed": 35.0, "elevation": 3.0, "azimuth": 4.0, "aoa": 12.0,
                              "spin": 15.0, "rho": 1.2, "mass": 0.19, "radius": 0.037,
                              "thickness": 0.026, "cl_scale": 1.1, "cd_scale": 0.9, "cm_scale": 1.2},
    "lands_no_aero": {"elevation": 2.0, "aoa": 0.0, "aero": False},
}


def reference(case: dict, t: float = 0.3, wind=(0.0, 0.0, 0.0)):
    """puckapp.physics.simulate for the same launch: what `puckapp simulate --time t` prints."""
    c = {"x0": 0.0, "y0": 0.0, "z0": 0.0127, "speed": 30.0, "elevation": 7.0, "azimuth": 0.0,
         "aoa": 20.0, "spin": 25.0, **case}
    params = ModelParams(puck=Puck(c.get("mass", 0.170), c.get("radius", 0.0381), c.get("thickness", 0.0254)),
                         rho=c.get("rho", 1.29), aero=c.get("aero", True), magnus=c.get("magnus", False),
                         cl_scale=c.get("cl_scale", 1.0), cd_scale=c.get("cd_scale", 1.0),
                         cm_scale=c.get("cm_scale", 1.0), wind=wind)
    launch = launch_from_angles(c["speed"], c["elevation"], c["azimuth"], c["aoa"], c["spin"],
                                (c["x0"], c["y0"], c["z0"]))
    return simulate(launch, params, Stop(time=t)), params, launch


def fmpy_run(fmu_dir, start: dict, t: float = 0.3, h: float = 0.001):
    from fmpy import simulate_fmu

    return simulate_fmu(str(fmu_dir), stop_time=t, output_interval=h, start_values=start)


def test_model_description_validates_and_has_the_contract(fmu_path):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_path)) == []
    md = read_model_description(str(fmu_path))
    v = {x.name: x for x in md.modelVariables}
    assert {n for n, x in v.items() if x.causality == "parameter"} == set(PARAMS)
    assert all(v[n].variability == "fixed" for n in PARAMS)
    assert v["aero"].type == v["magnus"].type == "Boolean"
    assert v["aero"].start in ("true", True) and v["magnus"].start in ("false", False)
    assert {n for n, x in v.items() if x.causality == "input"} == {"wind_x", "wind_y", "wind_z"}
    assert all(v[n].variability == "continuous" for n in ("wind_x", "wind_y", "wind_z"))
    assert {n for n, x in v.items() if x.causality == "output"} == {*OUTPUTS, "hit_ice"}
    assert all(v[n].variability == "continuous" for n in OUTPUTS)
    assert v["hit_ice"].type == "Boolean" and v["hit_ice"].variability == "discrete"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert (v["y"].unit, v["vy"].unit, v["spin"].unit, v["alpha"].unit, v["wind_y"].unit) == \
        ("m", "m/s", "rev/s", "deg", "m/s")
    # Defaults equal simulate's: the regulation puck at the thesis's rink, lying on the ice.
    assert float(v["z0"].start) == 0.0127 and float(v["rho"].start) == 1.29
    assert float(v["mass"].start) == 0.17 and float(v["radius"].start) == 0.0381


def test_fmu_ships_the_physics_and_requirements(fmu_path):
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
        req = zf.read("resources/requirements.txt").decode()
    for f in ("resources/PuckFlight.py", "resources/puckapp/__init__.py", "resources/puckapp/errors.py",
              "resources/puckapp/physics/dynamics.py", "resources/puckapp/physics/cosim.py",
              "resources/puckapp/physics/data/default_coefficients.csv", "binaries/linux64/PuckFlight.so"):
        assert f in names
    assert not any("__pycache__" in n for n in names)
    assert not any(n.startswith("resources/puckapp/cli") for n in names)
    assert "numpy" in req and "scipy" in req


@pytest.mark.parametrize("name", list(CASES))
def test_fmpy_agrees_with_simulate(fmu_dir, name):
    case = CASES[name]
    ref, _, _ = reference(case)
    res = fmpy_run(fmu_dir, case)
    last = res[-1]
    assert last["time"] == pytest.approx(0.3)
    pos = np.array([last["x"], last["y"], last["z"]])
    # A landing is where the rim touches the ice, which depends on the face normal and so on the
    # orientation rows' looser tolerance (~1e-4 rad): 1e-4 m there, 1e-6 m in flight.
    assert np.max(np.abs(pos - ref.position)) < (1e-4 if ref.stopped_by == "ice" else 1e-6)
    assert np.max(np.abs(np.array([last["vx"], last["vy"], last["vz"]]) - ref.velocity)) < 1e-4
    q_fmu = np.array([last["q0"], last["q1"], last["q2"], last["q3"]])
    q_ref = np.array([ref.quaternion[3], *ref.quaternion[:3]])  # scalar first
    # Orientation and rates: within the integrator's orientation tolerance (ORIENT_RTOL 1e-3).
    assert min(np.abs(q_fmu - q_ref).max(), np.abs(q_fmu + q_ref).max()) < 1e-3
    omega = np.array([last["wx"], last["wy"], last["wz"]])
    assert np.max(np.abs(omega - ref.omega)) < 1e-3 * np.linalg.norm(ref.omega) + 1e-9
    assert last["speed_out"] == pytest.approx(ref.speed, abs=1e-4)
    assert last["alpha"] == pytest.approx(ref.alpha_deg, abs=0.05)
    assert bool(last["hit_ice"]) == (ref.stopped_by == "ice")
    if name == "lands_no_aero":
        assert ref.stopped_by == "ice" and ref.t < 0.3
        # The rim's lowest point is on the ice: z = (h/2)|n_z| + r sqrt(1 - n_z^2).
        nz = 2 * (last["q0"] ** 2 + last["q3"] ** 2) - 1
        rim = 0.5 * 0.0254 * abs(nz) + 0.0381 * math.sqrt(max(0.0, 1 - nz * nz))
        assert abs(last["z"] - rim) < 1e-6


def test_fmpy_agrees_with_the_cli(fmu_dir):
    out = subprocess.run([sys.executable, "-m", "puckapp", "simulate", "--speed", "30", "--elevation", "7",
                          "--azimuth", "0", "--aoa", "20", "--spin", "25", "--time", "0.3", "--json"],
                         capture_output=True, text=True, check=True)
    cli = json.loads(out.stdout)
    last = fmpy_run(fmu_dir, {})[-1]
    assert np.max(np.abs(np.array([last["x"], last["y"], last["z"]]) - cli["position_m"])) < 1e-6
    assert [last["q0"], last["q1"], last["q2"], last["q3"]] == pytest.approx(cli["quaternion_wxyz"], abs=1e-3)  # orientation tolerance, as above


def test_results_do_not_depend_on_the_communication_step(driver):
    ref = driver(name="fixed")
    for _ in range(300):
        ref.step(0.001)
    rng = np.random.default_rng(3)
    var = driver(name="variable")
    while var.t < 0.3 - 1e-12:
        var.step(min(float(rng.uniform(0.0002, 0.03)), 0.3 - var.t))
    sub = driver(name="max_step", start={"max_step": 0.0005})
    sub.step(0.1)
    sub.step(0.2)
    a, b, c = ref.outputs(), var.outputs(), sub.outputs()
    assert var.t == pytest.approx(0.3, abs=1e-12)
    assert np.max(np.abs(a[:3] - b[:3])) < 1e-6
    assert np.max(np.abs(a[:3] - c[:3])) < 1e-6
    assert np.max(np.abs(a[3:6] - b[3:6])) < 1e-5


def _physics_run(launch, params, schedule):
    """Physics-only run of a wind schedule [(t0, t1, wind)]: the same advance_state calls' meaning."""
    y = initial_state(launch, params)
    for t0, t1, wind in schedule:
        _, y, _ = advance_state(y, params.with_(wind=wind), t0, t1)
    return observables(y[:, None], params.with_(wind=schedule[-1][2]))


def test_head_wind_shortens_the_flight_as_the_physics_says(driver):
    calm = driver(name="calm")
    head = driver(name="head")
    late = driver(name="late")
    head.set("wind_y", -12.0)
    for k in range(300):
        if k == 150:
            late.set("wind_y", -12.0)
        for d in (calm, head, late):
            d.step(0.001)
    y_calm, y_head, y_late = (d.outputs()[1] for d in (calm, head, late))
    assert y_head < y_late < y_calm - 0.01
    _, params, launch = reference({})
    const = _physics_run(launch, params, [(0.0, 0.3, (0.0, -12.0, 0.0))])
    assert np.max(np.abs(head.outputs()[:3] - const.position[0])) < 1e-6
    piece = _physics_run(launch, params, [(0.0, 0.15, (0.0, 0.0, 0.0)), (0.15, 0.3, (0.0, -12.0, 0.0))])
    assert np.max(np.abs(late.outputs()[:3] - piece.position[0])) < 1e-6
    # alpha is air-relative: with the head wind it differs from the calm run's.
    assert abs(head.outputs()[OUTPUTS.index("alpha")] - calm.outputs()[OUTPUTS.index("alpha")]) > 0.05


def test_fmu_state_round_trip_reproduces_the_run_exactly(driver):
    a = driver(name="a", start={"magnus": True, "spin": -20.0})
    for _ in range(100):
        a.step(0.001)
    a.set("wind_x", 3.0)
    t_saved = a.t
    state = a.fmu.getFMUState()
    blob = a.fmu.serializeFMUState(state)
    first = []
    for _ in range(200):
        a.step(0.001)
        first.append(np.append(a.outputs(), a.hit_ice()))
    a.fmu.setFMUState(state)
    a.t = t_saved
    again = []
    for _ in range(200):
        a.step(0.001)
        again.append(np.append(a.outputs(), a.hit_ice()))
    assert np.array_equal(np.array(first), np.array(again))
    # The serialised state carries everything: a fresh instance with other parameters and no wind
    # continues exactly as the original did.
    b = driver(name="b", start={"speed": 12.0, "aero": False})
    b.fmu.setFMUState(b.fmu.deserializeFMUState(blob))
    b.t = t_saved
    other = []
    for _ in range(200):
        b.step(0.001)
        other.append(np.append(b.outputs(), b.hit_ice()))
    assert np.array_equal(np.array(first), np.array(other))
    a.fmu.freeFMUState(state)


def test_instances_in_one_process_are_independent(driver):
    alone = driver(name="alone")
    for _ in range(200):
        alone.step(0.001)
    a = driver(name="a")
    b = driver(name="b", start={"speed": 45.0, "magnus": True})
    for _ in range(200):
        a.step(0.001)
        b.step(0.002 if b.t < 0.4 else 0.0)
    assert np.array_equal(a.outputs(), alone.outputs())
    assert b.outputs()[1] > a.outputs()[1] + 1.0


def test_after_the_ice_the_puck_stays_there(driver):
    d = driver(start={"elevation": -3.0, "aoa": 0.0})
    seen = []
    for _ in range(200):
        d.step(0.01)
        seen.append((d.outputs(), d.hit_ice()))
    landed = [i for i, (_, hit) in enumerate(seen) if hit]
    assert landed and landed[0] < 5 and landed == list(range(landed[0], 200))
    rest = np.array([o for o, _ in seen[landed[0]:]])
    assert np.all(np.isfinite(rest))
    assert np.all(rest == rest[0])  # frozen at the impact state
    assert abs(rest[0][2]) < 1e-9


@pytest.mark.parametrize("bad", [{"mass": -0.17}, {"speed": math.nan}, {"rho": -1.0}, {"max_step": -1.0}])
def test_invalid_parameters_are_an_error_and_the_host_lives_on(driver, bad):
    from fmpy.fmi1 import FMICallException

    log = []
    with pytest.raises(FMICallException) as exc:
        driver(name="bad", start=bad, log=log)
    assert "fmi2ExitInitializationMode" in str(exc.value)
    assert exc.value.status >= 3  # fmi2Error or fmi2Fatal (pythonfmu 0.7 reports every Python error as fatal)
    name = next(iter(bad))
    assert any(status == 3 and "invalid parameters" in msg and name.split("_")[0] in msg for status, msg in log)
    good = driver(name="good")  # the same process goes on
    good.step(0.01)
    assert good.outputs()[1] > 0.2


def test_libcosim_runs_two_instances_and_agrees_with_fmpy(fmu_path, fmu_dir):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    other = {"speed": 24.0, "elevation": 10.0, "azimuth": 5.0, "magnus": True}
    ex = CosimExecution.from_step_size(step_size=1_000_000)  # 1 ms in ns
    a = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu_path), instance_name="puck_a"))
    b = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu_path), instance_name="puck_b"))
    ref = {v.name.decode(): v.reference for v in ex.slave_variables(a)}
    for k, v in other.items():
        if k == "magnus":
            ex.boolean_initial_value(b, ref[k], v)
        else:
            ex.real_initial_value(b, ref[k], v)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.simulate_until(target_time=300_000_000)
    assert ex.status().current_time == 300_000_000
    refs = [ref[n] for n in OUTPUTS]
    got_a = np.array(obs.last_real_values(a, refs))
    got_b = np.array(obs.last_real_values(b, refs))
    fa, fb = fmpy_run(fmu_dir, {})[-1], fmpy_run(fmu_dir, other)[-1]
    assert np.max(np.abs(got_a - np.array([fa[n] for n in OUTPUTS]))) < 1e-9
    assert np.max(np.abs(got_b - np.array([fb[n] for n in OUTPUTS]))) < 1e-9
    assert abs(got_a[0] - got_b[0]) > 0.1  # different launches, not one shared state


def test_fmu_runs_on_its_shipped_puckapp(fmu_path, tmp_path):
    """In a process that never imported puckapp, the FMU imports the copy inside its resources."""
    code = ("import sys; from fmpy import simulate_fmu; "
            f"r = simulate_fmu({str(fmu_path)!r}, stop_time=0.05, output_interval=0.001); "
            "import puckapp; print(r[-1]['y']); print(puckapp.__file__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                         check=True)
    y, where = out.stdout.split()[-2:]
    assert float(y) > 1.0
    assert "/resources/puckapp/__init__.py" in where.replace("\\", "/")


def test_native_host_runs_it_with_libpython_preloaded(fmu_dir, tmp_path):
    """A C host without Python: dlopen fails on libpython's symbols unless libpython is preloaded."""
    import os
    import shutil
    import sysconfig
    from pathlib import Path

    from fmpy import read_model_description

    cc = shutil.which("cc") or shutil.which("gcc")
    libpython = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")
    if cc is None or not libpython.name.endswith(".so") or not libpython.is_file():
        pytest.skip("needs a C compiler and a shared libpython")
    import fmpy

    host = tmp_path / "native_host"
    subprocess.run([cc, "-O1", "-I", str(Path(fmpy.__file__).parent / "c-code"), "-o", str(host),
                    str(Path(__file__).with_name("native_host.c")), "-ldl"], check=True)
    md = read_model_description(str(fmu_dir))
    vr_x = next(v.valueReference for v in md.modelVariables if v.name == "x")
    cmd = [str(host), str(fmu_dir), md.guid, str(vr_x)]
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    bare = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert bare.returncode == 1 and "undefined symbol" in bare.stdout
    pre = subprocess.run(cmd, capture_output=True, text=True, env={**env, "LD_PRELOAD": str(libpython)},
                         check=True)
    line = next(l for l in pre.stdout.splitlines() if l.startswith("t=0.3"))
    xyz = np.array([float(part.split("=")[1]) for part in line.split()[1:]])
    ref, _, _ = reference({})
    assert np.max(np.abs(xyz - ref.position)) < 2e-6  # printed with 9 decimals


def test_fmpy_runs_half_a_second_at_1ms_within_a_second(fmu_dir):
    import time

    fmpy_run(fmu_dir, {}, t=0.01)  # loads the binary and imports once
    t0 = time.perf_counter()
    res = fmpy_run(fmu_dir, {}, t=0.5, h=0.001)
    assert time.perf_counter() - t0 < 1.0
    assert len(res) == 501


def test_build_command_writes_the_fmu_and_rejects_bad_paths(tmp_path, capsys):
    from puckapp.cli.main import main

    out = tmp_path / "Puck.fmu"
    assert main(["fmu", "build", "--out", str(out)]) == 0
    assert zipfile.is_zipfile(out) and "wrote" in capsys.readouterr().out
    with zipfile.ZipFile(out) as zf:
        assert "modelDescription.xml" in zf.namelist()
    assert main(["fmu", "build", "--out", str(tmp_path / "nodir" / "P.fmu")]) == 2
    assert main(["fmu", "build", "--out", str(tmp_path / "P.zip")]) == 2
    assert "must end in .fmu" in capsys.readouterr().err
