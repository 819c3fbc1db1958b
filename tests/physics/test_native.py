"""The compiled flight core (physics/native) against the numpy reference it reproduces."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from puckapp.errors import PuckappError
from puckapp.physics import (Derivative, ModelParams, Stop, initial_state, initial_states, launch_from_angles,
                             load_table_csv, simulate, simulate_batch)
from puckapp.physics import compiled
from puckapp.physics.coefficients import DEFAULT_TABLE
from puckapp.physics.integrate import _fly_chunk, fly_one

NATIVE = Path(compiled.__file__).with_name("native")

pytestmark = pytest.mark.skipif(not compiled.status().available and shutil.which("cc") is None
                                and shutil.which("gcc") is None,
                                reason="no C compiler on this machine and no package manager was asked to install "
                                       "one: the numpy reference is used (tested everywhere else)")


def _user_table(tmp_path: Path):
    """A user CSV table unlike the default: rows every 7.5 deg up to 60 (extended to 90 by the model)."""
    alpha = np.arange(0.0, 60.1, 7.5)
    cd = 0.25 + 0.6 * np.sin(np.radians(alpha)) ** 2
    cl = 0.9 * np.sin(np.radians(2 * alpha)) * (alpha > 0)
    cm = 0.12 * np.sin(np.radians(2 * alpha)) * (1 - alpha / 120)
    rows = ["# a user table", "alpha_deg,cd,cl,cm"] + [f"{a:g},{d:.5f},{l:.5f},{m:.5f}"
                                                      for a, d, l, m in zip(alpha, cd, cl, cm)]
    path = tmp_path / "user_table.csv"
    path.write_text("\n".join(rows) + "\n")
    return load_table_csv(path, spin_decay=5e-6)


def _random_case(rng, table, slowest: float = 6.0):
    """A random launch and a random model: wind, Magnus, coefficient scales, sometimes the user table."""
    params = ModelParams(
        rho=float(rng.uniform(1.0, 1.4)),
        coefficients=table if rng.random() < 0.5 else ModelParams().coefficients,
        magnus=bool(rng.random() < 0.8), magnus_k=float(rng.uniform(0.0, 0.4)),
        cd_scale=float(rng.uniform(0.7, 1.3)), cl_scale=float(rng.uniform(0.5, 1.5)),
        cm_scale=float(rng.uniform(0.5, 1.5)), wind=tuple(float(w) for w in rng.normal(0.0, 3.0, 3)))
    launch = launch_from_angles(float(rng.uniform(slowest, 50.0)), float(rng.uniform(-3.0, 25.0)),
                                float(rng.normal(0.0, 5.0)), float(rng.uniform(-30.0, 60.0)),
                                float(rng.uniform(-40.0, 40.0)),
                                position=(float(rng.normal(0, 0.2)), 0.0, float(rng.uniform(0.0127, 0.6))))
    stop = Stop(plane_y=float(rng.uniform(2.0, 15.0))) if rng.random() < 0.85 else Stop(time=float(rng.uniform(0.05, 1.5)))
    return params, launch, stop


def test_500_random_launches_agree_with_the_numpy_reference(tmp_path):
    """Impact within 1e-6 m and flight time within 1e-5 s of the numpy reference, shot by shot.

    Both take the same DOP853 steps (same coefficients, tolerances and step control), so they agree to
    ~1e-11 m. On a rare shot (a lob, a grazing landing) a step-size decision falls at rounding-noise
    level: a 1-ulp difference (BLAS's summation order inside scipy) then seeds another, equally valid
    step sequence, and the two differ by the reference's own integration error. Such a shot is allowed
    only if its step times first part by <= 1e-9 s (noise, not a different equation) and the difference
    is within 5x the reference's own error against an rtol-1e-10 flight.
    """
    rng = np.random.default_rng(17)
    table = _user_table(tmp_path)
    dr, dt, codes, noisy = [], [], set(), 0
    for _ in range(500):
        params, launch, stop = _random_case(rng, table)
        y0 = initial_state(launch, params)
        rec: list = []
        t_ref, y_ref, c_ref = _fly_chunk(y0[:, None], params, stop, 1e-5, recorder=rec)
        t, y, code, rec_c = compiled.fly(y0, params, stop, 1e-5, record=True)
        assert code == c_ref[0]
        codes.add(code)
        d = float(np.linalg.norm(y[:3] - y_ref[:3, 0]))
        dr.append(d)
        dt.append(abs(t - float(t_ref[0])))
        if d > 1e-6:
            noisy += 1
            first = next(abs(a[0] - b[0]) for a, b in zip(rec, rec_c) if a[0] != b[0])
            assert first <= 1e-9, first
            truth = _fly_chunk(y0[:, None], params, stop, 1e-10)[1][:3, 0]
            assert d <= 5 * np.linalg.norm(y_ref[:3, 0] - truth), d
    dr = np.array(dr)
    assert codes == {0, 1, 2}  # plane, ice and time stops all exercised
    assert max(dt) <= 1e-5, max(dt)
    assert np.median(dr) <= 1e-9
    assert noisy <= 5  # 1% at most; 1 of these 500 on the machine of the first measurement
    print(f"compiled vs numpy over 500 launches: max {dr.max():.3g} m, {noisy} beyond 1e-6 m; "
          f"max flight-time difference {max(dt):.3g} s")


def test_derivative_and_coefficients_equal_the_numpy_equations(tmp_path):
    rng = np.random.default_rng(3)
    table = _user_table(tmp_path)
    for aero in (True, False):
        params = ModelParams(coefficients=table, magnus=True, magnus_k=0.3, wind=(1.0, -2.0, 0.5),
                             cd_scale=1.2, cl_scale=0.8, cm_scale=1.1, aero=aero)
        f = Derivative(params)
        for _ in range(50):
            y = initial_state(launch_from_angles(30, 7, 3, float(rng.uniform(-80, 80)), 25), params)
            y = y + rng.normal(0.0, 0.05, 14)
            ref = f(0.0, y)
            assert np.allclose(compiled.derivative(params, y), ref, rtol=1e-12, atol=1e-12)
    for tab in (table, ModelParams().coefficients):
        params = ModelParams(coefficients=tab)
        for a in np.linspace(-90.0, 90.0, 721):
            assert np.allclose(compiled.coefficients(params, a), tab.evaluate_scalar(float(a)), rtol=0, atol=1e-14)


def test_the_c_default_table_is_the_shipped_csv():
    """puck_params_default (the FMU's defaults) holds physics/data/default_coefficients.csv."""
    lib = compiled.library()
    p = compiled.CParams()
    lib.puck_params_default(p)
    table = load_table_csv(DEFAULT_TABLE)
    n = p.n_rows
    assert n == len(table.alpha_deg)
    for row, col in zip(p.rows, (table.alpha_deg, table.cd, table.cl, table.cm)):
        assert list(row[:n]) == list(col)
    assert p.spin_decay == table.cn
    d = ModelParams()
    assert (p.mass, p.radius, p.thickness, p.rho, p.gravity, p.magnus_k) == (
        d.puck.mass, d.puck.radius, d.puck.thickness, d.rho, d.gravity, d.magnus_k)


def test_batch_does_not_depend_on_threads_or_chunks():
    rng = np.random.default_rng(5)
    n = 300
    params = ModelParams(magnus=True, wind=(0.5, 1.0, 0.0))
    launches = [launch_from_angles(float(rng.uniform(15, 45)), float(rng.uniform(0, 15)), float(rng.normal(0, 3)),
                                   float(rng.uniform(0, 40)), float(rng.uniform(-30, 30))) for _ in range(n)]
    y0 = initial_states(np.array([l.position for l in launches]), np.array([l.velocity for l in launches]),
                        np.array([l.orientation for l in launches]), np.array([l.omega for l in launches]), params)
    stop = Stop(plane_y=10.0)
    runs = [compiled.fly_batch(y0, params, stop, 1e-5, chunk=c, n_threads=k)
            for c, k in ((65536, 1), (7, 2), (100, 3), (1, 0))]
    for t, y, code in runs[1:]:
        assert np.array_equal(t, runs[0][0]) and np.array_equal(y, runs[0][1]) and np.array_equal(code, runs[0][2])
    # each shot of the batch is exactly the single-shot flight
    for i in (0, 17, n - 1):
        t, y, code = fly_one(y0[:, i], params, stop, engine="compiled")
        assert t == runs[0][0][i] and np.array_equal(y, runs[0][1][:, i])
    # and the numpy reference flown shot by shot agrees (its stacked batch shares one step size among
    # all shots of a chunk, so it takes other steps and differs by its integration error, up to mm)
    for i in range(0, n, 30):
        t_ref, y_ref, _ = _fly_chunk(y0[:, i:i + 1], params, stop, 1e-5)
        assert np.linalg.norm(y_ref[:3, 0] - runs[0][1][:3, i]) <= 1e-6


def test_trajectories_and_stops_match_the_reference():
    launch = launch_from_angles(25, 12, 0, 25, 20)
    for stop in (Stop(plane_y=8.0), Stop(), Stop(time=0.4)):
        a = simulate(launch, stop=stop, trajectory=True, engine="compiled")
        b = simulate(launch, stop=stop, trajectory=True, engine="numpy")
        assert a.stopped_by == b.stopped_by
        assert abs(a.t - b.t) <= 1e-9
        assert a.trajectory.t.shape == b.trajectory.t.shape
        assert np.max(np.abs(a.trajectory.obs.position - b.trajectory.obs.position)) <= 1e-8
    # a launch at or past the plane, or on the ice, stops at once in both
    for stop, pos in ((Stop(plane_y=0.0), (0.0, 0.0, 0.2)), (Stop(plane_y=5.0), (0.0, 0.0, 0.0))):
        l0 = launch_from_angles(20, 5, 0, 10, 10, position=pos)
        assert simulate(l0, stop=stop, engine="compiled") == simulate(l0, stop=stop, engine="numpy")


def test_step_budget_is_deterministic_and_named():
    launch = launch_from_angles(30, 7, 0, 20, 25)
    for engine in ("compiled", "numpy"):
        with pytest.raises(PuckappError, match=r"flight integration stopped: more than 5 integrator steps"):
            simulate(launch, stop=Stop(plane_y=10.0, max_steps=5), engine=engine)
    lob = launch_from_angles(30, 60, 0, 20, 25)  # flies longer: more steps than the others
    pos, vel, quat, omega = (np.array([a, a, b]) for a, b in zip(
        (launch.position, launch.velocity, launch.orientation, launch.omega),
        (lob.position, lob.velocity, lob.orientation, lob.omega)))
    stop = Stop(plane_y=10.0, max_steps=40)
    assert simulate(launch, stop=stop, engine="compiled").stopped_by == "plane"
    with pytest.raises(PuckappError, match=r"more than 40 integrator steps .*\(shot 3\)"):
        simulate_batch(pos, vel, quat, omega, stop=stop, engine="compiled")


def test_c_sources_are_portable_c99_with_libm_only(tmp_path):
    """puck_core.c alone compiles as strict C99 without warnings and needs only libc/libm symbols."""
    cc = shutil.which("gcc") or shutil.which("cc")
    obj = tmp_path / "puck_core.o"
    subprocess.run([cc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2", "-c",
                    str(NATIVE / "puck_core.c"), "-o", str(obj)], check=True)
    nm = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout.split()
    undefined = {s for s in nm if s not in ("U", "w")}
    allowed = {"asin", "sqrt", "hypot", "nextafter", "pow", "fabs", "memset", "memcpy", "__stack_chk_fail"}
    assert undefined <= allowed, undefined - allowed


def test_fallback_is_said_and_concurrent_builds_are_safe(tmp_path):
    """No compiler: doctor says the numpy reference is used; two processes building at once both load."""
    env = dict(os.environ, PUCKAPP_NATIVE_CACHE=str(tmp_path / "nocc"), CC=str(tmp_path / "no-such-cc"))
    code = ("from puckapp.physics import compiled, simulate, launch_from_angles, Stop;"
            "print(compiled.status().line());"
            "print(simulate(launch_from_angles(30, 7, 0, 20, 25), stop=Stop(plane_y=10.0)).t)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    assert out.startswith("compiled core: no (") and "numpy reference" in out
    assert abs(float(out.split()[-1]) - simulate(launch_from_angles(30, 7, 0, 20, 25), stop=Stop(plane_y=10.0)).t) < 1e-9
    env = dict(os.environ, PUCKAPP_NATIVE_CACHE=str(tmp_path / "shared"))
    env.pop("CC", None)
    code = "from puckapp.physics import compiled; s = compiled.status(); assert s.available, s; print(s.library)"
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True)
             for _ in range(3)]
    libs = {p.communicate(timeout=300)[0].strip() for p in procs}
    assert all(p.returncode == 0 for p in procs)
    assert len(libs) == 1
    assert [f.name for f in (tmp_path / "shared").iterdir()] == [Path(libs.pop()).name]  # no temp file left


def test_bench_flight_reports_the_contract_keys():
    """`puckapp bench --json` keys (speed is measured, not asserted; the impact difference is accuracy)."""
    from puckapp.cli.bench import bench_flight

    r = bench_flight(100, 10.0, 100)
    for key in ("speedup", "single_shot_ms", "max_impact_diff_m", "batch_shots_per_s", "numpy_batch_shots_per_s",
                "reference_shots_per_s", "speedup_vs_numpy_batch", "compiled_core_status"):
        assert key in r
    assert r["compiled_core"] is True and r["compiled_core_status"].startswith("compiled core: yes")
    assert r["compared_shots"] == 100
    assert 0.0 <= r["max_impact_diff_m"] <= 1e-6
    assert r["speedup"] > 0 and r["single_shot_ms"] > 0
