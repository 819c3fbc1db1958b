"""PuckFlight.fmu: model description, agreement with `puckapp simulate`, stepping, wind, state, errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import zipfile

import numpy as np
import pytest


from puckapp.physics import Stop, advance_state, initial_state, observables, simulate
from puckapp.physics.model import DEFAULT_MAGNUS_K

from fmu_helpers import OUTPUTS, reference
PARAMS = ("x0", "y0", "z0", "speed", "elevation", "azimuth", "aoa", "spin", "rho", "mass", "radius",
          "thickness", "aero", "magnus", "cl_scale", "cd_scale", "cm_scale", "max_step", "magnus_k")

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
    assert {n for n, x in v.items() if x.causality == "output"} == {*OUTPUTS, "hit_ice", "impact_time", "distance"}
    assert all(v[n].variability == "continuous" for n in (*OUTPUTS, "distance"))
    assert v["hit_ice"].type == "Boolean" and v["hit_ice"].variability == "discrete"
    assert v["impact_time"].variability == "discrete" and v["impact_time"].unit == "s"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert (v["y"].unit, v["vy"].unit, v["spin"].unit, v["alpha"].unit, v["wind_y"].unit, v["distance"].unit) == \
        ("m", "m/s", "rev/s", "deg", "m/s", "m")
    # Defaults equal simulate's: the regulation puck at the thesis's rink, lying on the ice.
    assert float(v["z0"].start) == 0.0127 and float(v["rho"].start) == 1.29
    assert float(v["mass"].start) == 0.17 and float(v["radius"].start) == 0.0381
    assert float(v["magnus_k"].start) == pytest.approx(DEFAULT_MAGNUS_K)
    # min/max say exactly what is accepted: an open bound is the nearest double inside it.
    ranges = {n: (v[n].min, v[n].max) for n in PARAMS if v[n].type == "Real"}
    tiny, below_90 = repr(math.nextafter(0.0, 1.0)), repr(math.nextafter(90.0, 0.0))
    assert ranges["rho"] == (tiny, "5.0") and ranges["aoa"] == ("-90.0", "90.0")
    assert ranges["elevation"] == ("-" + below_90, below_90) and ranges["speed"] == (tiny, "100.0")
    assert all(ranges[n][0] == tiny for n in ("mass", "radius", "thickness"))
    assert all(ranges[n][0] == "0.0" for n in ("cl_scale", "cd_scale", "cm_scale", "max_step", "magnus_k"))
    assert ranges["x0"] == ("-100.0", "100.0") and ranges["z0"] == ("0.0", "100.0")
    assert ranges["spin"] == ("-200.0", "200.0") and ranges["azimuth"] == (None, None)


def test_outputs_have_no_direct_feedthrough_and_measured_initial_dependencies(fmu_path):
    import xml.etree.ElementTree as ET

    root = ET.fromstring(zipfile.ZipFile(fmu_path).read("modelDescription.xml"))
    names = [sv.get("name") for sv in root.find("ModelVariables")]
    index = {n: str(i) for i, n in enumerate(names, start=1)}
    outputs = [n for n, sv in zip(names, root.find("ModelVariables")) if sv.get("causality") == "output"]
    structure = root.find("ModelStructure")
    out_nodes = structure.find("Outputs").findall("Unknown")
    assert [u.get("index") for u in out_nodes] == [index[n] for n in outputs]
    assert all(u.get("dependencies") == "" for u in out_nodes)  # wind changes outputs only via a step
    init = {names[int(u.get("index")) - 1]: {names[int(i) - 1] for i in u.get("dependencies").split()}
            for u in structure.find("InitialUnknowns").findall("Unknown")}
    assert set(init) == set(outputs)
    assert init["x"] == {"x0"} and init["z"] == {"z0"} and init["distance"] == set()
    assert init["vy"] == {"speed", "elevation", "azimuth"}
    assert init["speed_out"] == {"speed"}
    assert init["hit_ice"] == {"z0"} and init["impact_time"] == {"z0"}
    assert {"wind_x", "wind_y", "wind_z", "speed", "aoa"} <= init["alpha"]  # air-relative
    assert not any({"wind_x", "wind_y", "wind_z"} & deps for n, deps in init.items() if n != "alpha")


def test_default_experiment_covers_the_default_shot_to_the_ice(fmu_path):
    from fmpy import read_model_description

    de = read_model_description(str(fmu_path)).defaultExperiment
    ref, _, _ = reference({}, t=None)
    assert ref.stopped_by == "ice" and 1.0 < ref.t < float(de.stopTime) <= ref.t + 0.2
    assert float(de.stepSize) == 0.001


def test_fmu_ships_the_physics_under_its_own_name_and_requirements(fmu_path):
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
        req = zf.read("resources/requirements.txt").decode()
        module, cls = zf.read("resources/slavemodule.txt").decode().split()
        pkg = module.lower()
        cosim = zf.read(f"resources/{pkg}/puckapp/physics/cosim.py").decode()
    assert cls == "PuckFlight" and module.startswith("PuckFlight_") and len(module) == len("PuckFlight_") + 12
    for f in (f"resources/{module}.py", f"resources/{pkg}/slave.py", f"resources/{pkg}/slavebase.py",
              f"resources/{pkg}/puckapp/__init__.py", f"resources/{pkg}/puckapp/errors.py",
              f"resources/{pkg}/puckapp/physics/dynamics.py",
              f"resources/{pkg}/puckapp/physics/data/default_coefficients.csv",
              f"resources/{pkg}/pythonfmu/fmi2slave.py", "binaries/linux64/PuckFlight.so"):
        assert f in names
    assert not any("__pycache__" in n for n in names)
    assert not any("/puckapp/cli" in n or "/puckapp/capture" in n for n in names)
    assert not any(n.startswith("resources/puckapp/") or n.startswith("resources/pythonfmu/") for n in names)
    assert f"from {pkg}.puckapp.physics.integrate import" in cosim and "from puckapp." not in cosim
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
    q = np.array([last["q0"], last["q1"], last["q2"], last["q3"]])  # continuous: the sign may differ
    q_cli = np.array(cli["quaternion_wxyz"])
    assert min(np.abs(q - q_cli).max(), np.abs(q + q_cli).max()) < 1e-3  # orientation tolerance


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


@pytest.mark.parametrize("bad", [{"mass": -0.17}, {"speed": math.nan}, {"rho": 0.0}, {"max_step": -1.0},
                                 {"elevation": 90.0}])
def test_invalid_parameters_are_an_error_at_the_end_of_initialisation(own_fmu_path, fmu_dir, driver, bad):
    """(own_fmu_path: the statuses and the logging without debug logging are puckapp's binary's.)"""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    from fmu_helpers import _callbacks

    log = []
    md = read_model_description(str(fmu_dir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(fmu_dir), modelIdentifier="PuckFlight", instanceName="bad")
    fmu.instantiate(loggingOn=False, callbacks=_callbacks(
        lambda _e, _i, status, cat, msg: log.append((status, cat.decode(), msg.decode()))))
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    name, value = next(iter(bad.items()))
    fmu.setReal([vr[name]], [value])  # fmi2Warning (fmpy does not raise): refused, reported again below
    with pytest.raises(FMICallException) as exc:
        fmu.exitInitializationMode()
    assert exc.value.status == 3  # fmi2Error
    assert [(s, c) for s, c, _ in log] == [(1, "logStatusWarning"), (3, "logStatusError")]
    assert name in log[1][2] and "invalid parameters" in log[1][2]
    with pytest.raises(FMICallException) as exc:
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)
    assert exc.value.status == 3  # the instance is in the error state
    fmu.reset()  # and fmi2Reset starts over
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    assert fmu.getReal([vr["y"]])[0] > 0.2
    fmu.terminate()
    fmu.freeInstance()


def test_a_fixed_parameter_cannot_change_after_initialisation(own_fmu_path, driver):
    from fmpy.fmi1 import FMICallException

    log = []
    d = driver(log=log)
    d.step(0.01)
    with pytest.raises(FMICallException) as exc:
        d.set("speed", 45.0)
    assert exc.value.status == 3
    assert d.get("speed") == 30.0
    assert any(cat == "logStatusError" and "fixed parameter" in msg and "not applied" in msg
               for _, cat, msg in log)
    ref = driver(name="ref")
    ref.step(0.01)
    d.step(0.01)
    ref.step(0.01)
    assert np.array_equal(d.outputs(), ref.outputs())  # still flying at 30 m/s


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


def test_quaternion_output_is_continuous_and_the_same_pose_as_simulate(driver):
    d = driver(start={"spin": 25.0})
    prev = d.outputs()[6:10]
    assert prev[0] >= 0  # the launch output: scalar part >= 0
    for _ in range(500):
        d.step(0.001)
        q = d.outputs()[6:10]
        assert abs(np.linalg.norm(q) - 1) < 1e-12
        assert np.dot(q, prev) > 0.9  # 25 rev/s turns the puck 9 deg per ms: no sign flips
        prev = q
    ref, _, _ = reference({}, t=0.5)
    q_ref = np.array([ref.quaternion[3], *ref.quaternion[:3]])
    assert min(np.abs(prev - q_ref).max(), np.abs(prev + q_ref).max()) < 1e-3


def test_impact_time_and_distance_agree_with_simulate(driver):
    case = {"elevation": 2.0, "aoa": 0.0, "aero": False}
    ref, params, launch = reference(case, t=None)
    # The landing is where the rim touches the ice, which depends on the face normal; a single long
    # simulate step lets the normal wander within the orientation tolerance (~1e-4 rad, ~3 us here),
    # so the reference is flown at a tight tolerance.
    ref = simulate(launch, params, Stop(), rtol=1e-9)
    fine = driver(name="fine", start=case)
    coarse = driver(name="coarse", start=case)
    assert fine.get("impact_time") == -1.0 and fine.get("distance") == 0.0
    while fine.t < 0.6:
        fine.step(0.001)
    rng = np.random.default_rng(5)
    while coarse.t < 0.6:
        coarse.step(float(rng.uniform(0.0003, 0.05)))
    assert ref.stopped_by == "ice"
    for d in (fine, coarse):
        assert d.hit_ice()
        assert d.get("impact_time") == pytest.approx(ref.t, abs=2e-6)
    # the path length: the trajectory sampled at 1 ms, chord by chord (a 1e-9 relative underestimate)
    traj = simulate(launch, params, Stop(), trajectory=True, sample_dt=0.0005, rtol=1e-9).trajectory
    path = float(np.sum(np.linalg.norm(np.diff(traj.obs.position, axis=0), axis=1)))
    assert fine.get("distance") == pytest.approx(path, abs=1e-5)
    assert coarse.get("distance") == pytest.approx(fine.get("distance"), abs=1e-5)
    # in flight, before the impact, the outputs say so
    mid = driver(name="mid", start=case)
    mid.step(0.1)
    assert mid.get("impact_time") == -1.0 and not mid.hit_ice()
    assert 0.1 * ref.speed * 0.95 < mid.get("distance") < 0.1 * 30.0 * 1.01


def test_fast_outputs_equal_the_physics_observables():
    from puckapp.physics.cosim import CosimSetup, output_values

    setup = CosimSetup()
    params = setup.params((1.5, -4.0, 0.3))
    y0 = setup.initial_state(params)
    rng = np.random.default_rng(11)
    for _ in range(200):
        y = y0.copy()
        y[3:6] = rng.normal(size=3) * 15
        y[6:10] = rng.normal(size=4) * rng.uniform(0.5, 2.0)  # a slightly non-unit frame quaternion
        y[10:13] = rng.normal(size=3) * 2e-3
        y[13] = rng.uniform(-200, 200)
        o = observables(y[:, None], params)
        ref = np.array([*o.position[0], *o.velocity[0], o.quaternion[0, 3], *o.quaternion[0, :3],
                        *o.omega[0], o.speed[0], o.alpha_deg[0]])
        assert np.max(np.abs(np.array(output_values(y, params)) - ref)) < 1e-9


def test_build_command_writes_the_fmu_and_rejects_bad_paths(tmp_path, capsys, monkeypatch):
    from puckapp.cli.main import main

    out = tmp_path / "Puck.fmu"
    assert main(["fmu", "build", "--out", str(out)]) == 0
    assert zipfile.is_zipfile(out) and "wrote" in capsys.readouterr().out
    with zipfile.ZipFile(out) as zf:
        assert "modelDescription.xml" in zf.namelist()
    assert main(["fmu", "build", "--out", str(tmp_path / "nodir" / "P.fmu")]) == 2
    assert main(["fmu", "build", "--out", str(tmp_path / "P.zip")]) == 2
    assert "must end in .fmu" in capsys.readouterr().err
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["fmu", "build"]) == 0
    assert zipfile.is_zipfile(elsewhere / "PuckFlight.fmu")


def test_build_command_works_from_any_folder_in_a_fresh_process(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "puckapp", "fmu", "build"], cwd=tmp_path,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "PuckFlight.fmu").is_file() and "GUID" in proc.stdout
