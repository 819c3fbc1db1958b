"""The native PuckFlight.fmu (`puckapp fmu build`, the default kind): compiled core only, no Python.

Hosts: a plain C host compiled here with gcc (under `env -i PATH=/usr/bin:/bin`) and with mingw-w64
(under Wine), fmpy, libcosim; sources/ built alone; the binaries' glibc symbol versions.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import reference

HERE = Path(__file__).resolve().parent
NATIVE = HERE.parent.parent / "fmu" / "native"
CLEAN_ENV = {"PATH": "/usr/bin:/bin"}


def _tool(name: str, package: str) -> str:
    """The tool's path; a skip only where it is missing and no package manager could install it."""
    path = shutil.which(name)
    if path:
        return path
    if shutil.which("apt-get") or shutil.which("dnf") or shutil.which("brew"):
        pytest.fail(f"{name} is missing: install {package} (.ci/run does with apt-get)")
    pytest.skip(f"{name} is missing and this machine has no package manager to install {package}")


@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory) -> Path:
    from puckapp.cli.fmu_native import build_native

    return build_native(tmp_path_factory.mktemp("native") / "PuckFlight.fmu").path


@pytest.fixture(scope="session")
def native_dir(native_fmu, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("native_unzipped")
    zipfile.ZipFile(native_fmu).extractall(out)
    return out


def _guid(fmu_dir: Path) -> str:
    return ET.parse(fmu_dir / "modelDescription.xml").getroot().get("guid")


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    gcc = _tool("gcc", "gcc")
    exe = tmp_path_factory.mktemp("c_host") / "fmi_host"
    subprocess.run([gcc, "-std=c99", "-O2", f"-I{NATIVE}", "-o", str(exe), str(HERE / "fmi_host.c"), "-ldl"],
                   check=True, capture_output=True)
    return exe


def _run_host(cmd: list[str], env: dict, timeout: float = 120) -> str:
    """Run a host to its exit; output through files, not pipes: Wine's server and service processes
    outlive the host and would hold a pipe open."""
    import tempfile

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        r = subprocess.run(cmd, stdout=out, stderr=err, stdin=subprocess.DEVNULL, env=env, timeout=timeout)
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    assert r.returncode == 0 and stdout.rstrip().endswith("OK"), (
        f"exit {r.returncode}\nstdout:\n{stdout[-4000:]}\nstderr:\n{stderr[-2000:]}")
    return stdout


def test_the_c_glue_and_the_model_description_agree_on_value_references(native_dir):
    from puckapp.cli.fmu_native import VARIABLES, c_enum

    enum = c_enum((NATIVE / "puckflight_fmi2.c").read_text())
    enum.pop("N_VR", None)
    assert enum == {v.name: v.vr for v in VARIABLES}
    md = ET.parse(native_dir / "modelDescription.xml").getroot()
    declared = {sv.get("name"): int(sv.get("valueReference")) for sv in md.iter("ScalarVariable")}
    assert declared == enum


def test_the_binaries_hold_the_compiled_model_only(native_fmu, native_dir):
    names = zipfile.ZipFile(native_fmu).namelist()
    assert "binaries/linux64/PuckFlight.so" in names and "binaries/win64/PuckFlight.dll" in names
    assert not [n for n in names if n.endswith(".py")]
    objdump = _tool("objdump", "binutils")
    so = native_dir / "binaries" / "linux64" / "PuckFlight.so"
    dyn = subprocess.run([objdump, "-p", str(so)], capture_output=True, text=True, check=True).stdout
    needed = sorted(re.findall(r"NEEDED\s+(\S+)", dyn))
    assert set(needed) <= {"libc.so.6", "libm.so.6"}, needed
    mingw_objdump = shutil.which("x86_64-w64-mingw32-objdump")
    if mingw_objdump:
        pe = subprocess.run([mingw_objdump, "-p", str(native_dir / "binaries" / "win64" / "PuckFlight.dll")],
                            capture_output=True, text=True, check=True).stdout
        dlls = {d.lower() for d in re.findall(r"DLL Name: (\S+)", pe)}
        assert dlls <= {"kernel32.dll", "msvcrt.dll"}, dlls


def test_linux64_needs_no_glibc_newer_than_2_17(native_dir):
    objdump = _tool("objdump", "binutils")
    so = native_dir / "binaries" / "linux64" / "PuckFlight.so"
    out = subprocess.run([objdump, "-T", str(so)], capture_output=True, text=True, check=True).stdout
    versions = sorted({tuple(map(int, v.split("."))) for v in re.findall(r"GLIBC_(\d+(?:\.\d+)+)", out)})
    print("GLIBC versions referenced:", [".".join(map(str, v)) for v in versions])
    assert versions, "objdump -T shows no versioned glibc symbol: not a glibc binary?"
    assert max(versions) <= (2, 17), out


def test_a_plain_c_host_runs_it_20_times_without_python(native_dir, c_host):
    guid = _guid(native_dir)
    first = _run_host([str(c_host), str(native_dir), guid, "cycles", "1000"], CLEAN_ENV)
    growth = int(re.search(r"growth_kb=(-?\d+)", first).group(1))
    print(re.search(r"cycles=.*", first).group(0))
    assert growth < 1024, f"1000 instantiate/free cycles grew the resident memory by {growth} kB"
    landing = re.search(r"impact_time=(\S+) distance=(\S+)", first)
    print(f"native FMU, 1 ms steps: lands at {float(landing.group(1)):.6f} s after {float(landing.group(2)):.4f} m")
    for _ in range(19):
        assert _run_host([str(c_host), str(native_dir), guid], CLEAN_ENV) .splitlines()[-1] == "OK"


def test_the_win64_binary_runs_under_wine_20_times(native_dir, c_host, tmp_path_factory):
    mingw = _tool("x86_64-w64-mingw32-gcc", "gcc-mingw-w64-x86-64")
    wine = _tool("wine", "wine64 and wine")
    exe = tmp_path_factory.mktemp("wine_host") / "fmi_host.exe"
    subprocess.run([mingw, "-std=c99", "-O2", f"-I{NATIVE}", "-o", str(exe), str(HERE / "fmi_host.c")],
                   check=True, capture_output=True)
    env = {**CLEAN_ENV, "HOME": str(tmp_path_factory.mktemp("wine_home")),
           "WINEPREFIX": str(tmp_path_factory.mktemp("wineprefix")), "WINEDEBUG": "-all"}
    win_dir = "Z:" + str(native_dir).replace("/", "\\")
    guid = _guid(native_dir)
    # One persistent wineserver for the 20 runs (else each run starts and stops its own, ~5 s each);
    # the first run also creates the prefix (~20-40 s once).
    server = shutil.which("wineserver")
    outs = [_run_host([wine, str(exe), win_dir, guid], env, timeout=300)]
    if server:
        subprocess.run([server, "-p"], env=env, check=False, timeout=60, stdin=subprocess.DEVNULL,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        outs += [_run_host([wine, str(exe), win_dir, guid], env, timeout=120) for _ in range(19)]
    finally:
        if server:
            subprocess.run([server, "-k"], env=env, check=False, timeout=60, stdin=subprocess.DEVNULL,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    linux = _run_host([str(c_host), str(native_dir), guid], CLEAN_ENV)
    pos = [re.search(r"t=0.3 x=(\S+) y=(\S+) z=(\S+)", o).groups() for o in (outs[0], linux)]
    print("win64 under Wine:", pos[0], "linux64:", pos[1])
    assert np.allclose(np.array(pos[0], float), np.array(pos[1], float), rtol=0, atol=1e-9)


def test_the_sources_alone_build_a_working_binary(native_dir, c_host, tmp_path):
    gcc = _tool("gcc", "gcc")
    src = tmp_path / "sources"
    shutil.copytree(native_dir / "sources", src)
    bd = ET.parse(src / "buildDescription.xml").getroot()
    files = [f.get("name") for f in bd.iter("SourceFile")]
    assert files and all((src / f).is_file() for f in files)
    fmu = tmp_path / "fmu"
    shutil.copytree(native_dir, fmu)
    shutil.rmtree(fmu / "binaries")
    (fmu / "binaries" / "linux64").mkdir(parents=True)
    r = subprocess.run([gcc, "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-o",
                        str(fmu / "binaries" / "linux64" / "PuckFlight.so"), *files, "-lm"],
                       cwd=src, capture_output=True, text=True, env={**os.environ, **CLEAN_ENV})
    assert r.returncode == 0, r.stderr
    _run_host([str(c_host), str(fmu), _guid(fmu)], CLEAN_ENV)


def test_fmpy_validates_it_and_the_description_is_exact(native_fmu, native_dir):
    from fmpy.validation import validate_fmu

    import puckapp

    assert validate_fmu(str(native_fmu)) == []
    md = ET.parse(native_dir / "modelDescription.xml").getroot()
    assert md.get("version") == puckapp.__version__
    assert f"puckapp {puckapp.__version__}" in md.get("generationTool")
    reals = {sv.get("name"): sv.find("Real") for sv in md.iter("ScalarVariable") if sv.find("Real") is not None}
    speed, elevation = reals["speed"], reals["elevation"]
    assert float(speed.get("max")) == 100.0 and 0.0 < float(speed.get("min")) < 1e-300
    assert float(elevation.get("min")) == math.nextafter(-90.0, 0.0)
    assert float(elevation.get("max")) == math.nextafter(90.0, 0.0)
    assert float(reals["aoa"].get("min")) == -90.0 and float(reals["spin"].get("max")) == 200.0
    assert float(md.find("DefaultExperiment").get("stopTime")) == pytest.approx(1.1)
    units = {u.get("name") for u in md.iter("Unit")}
    assert {r.get("unit") for r in reals.values() if r.get("unit")} <= units


def _fmpy_at(fmu: Path, t: float, start: dict | None = None, step: float = 0.001):
    from fmpy import simulate_fmu

    r = simulate_fmu(str(fmu), stop_time=t, output_interval=step, start_values=start or {})
    return r


CASES = [{}, {"speed": 42.0, "elevation": 12.0, "azimuth": -8.0, "aoa": 5.0, "spin": -30.0,
              "magnus": True, "rho": 1.2, "cd_scale": 1.1, "cl_scale": 0.9, "cm_scale": 1.2}]


@pytest.mark.parametrize("case", CASES)
def test_fmpy_agrees_with_simulate_to_a_micrometre(native_fmu, case):
    rows = _fmpy_at(native_fmu, 0.3, case)
    flight, _, _ = reference(case, t=0.3)
    got = np.array([rows[-1][k] for k in ("x", "y", "z")])
    diff = np.abs(got - np.array(flight.position)).max()
    print(f"fmpy vs simulate at 0.3 s ({case or 'defaults'}): {diff:.2e} m")
    assert diff <= 1e-6


def test_fmpy_landing_figures(native_fmu):
    rows = _fmpy_at(native_fmu, 1.1)
    last = rows[-1]
    flight, _, _ = reference({}, t=None)
    print(f"fmpy, 1 ms steps: impact_time {last['impact_time']:.6f} s, distance {last['distance']:.4f} m, "
          f"y {last['y']:.4f} m; puckapp simulate: {flight.t:.6f} s, y {flight.position[1]:.4f} m")
    # the ice stop is located on each integrator step's interpolant: 1 ms restarts and simulate's one
    # run place it ~1e-5 s apart (25 m/s: ~0.2 mm); during the flight they agree to 1e-6 m (above)
    assert bool(last["hit_ice"]) and abs(last["impact_time"] - flight.t) < 3e-5
    assert abs(last["y"] - flight.position[1]) < 1e-3


def test_invalid_start_values_raise_in_fmpy(native_fmu):
    from fmpy import simulate_fmu

    with pytest.raises(Exception, match="(?i)exitInitializationMode|fmi2Error|status"):
        simulate_fmu(str(native_fmu), stop_time=0.1, output_interval=0.001, start_values={"speed": -5.0})


def test_libcosim_agrees_with_simulate(native_fmu):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=1_000_000)
    a = ex.add_local_slave(CosimLocalSlave(fmu_path=str(native_fmu), instance_name="puck_a"))
    b = ex.add_local_slave(CosimLocalSlave(fmu_path=str(native_fmu), instance_name="puck_b"))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(a)}
    ex.real_initial_value(b, vr["speed"], 40.0)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.simulate_until(target_time=300_000_000)
    for slave, case in ((a, {}), (b, {"speed": 40.0})):
        got = np.array(obs.last_real_values(slave, [vr["x"], vr["y"], vr["z"]]))
        flight, _, _ = reference(case, t=0.3)
        diff = np.abs(got - np.array(flight.position)).max()
        print(f"libcosim vs simulate at 0.3 s ({case or 'defaults'}): {diff:.2e} m")
        assert diff <= 1e-6


def test_a_default_and_a_profile_build_in_one_process(tmp_path):
    """Two builds side by side: their own parameters and table, and each refuses the other's state."""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    from puckapp.cli.fmu_native import ProfileInfo, build_native
    from puckapp.physics.coefficients import CoefficientTable, default_table

    d = default_table()
    table = CoefficientTable(d.alpha_deg, tuple(c * 1.15 for c in d.cd), d.cl, d.cm, d.cn, "rink2.csv")
    params = {"cl_scale": 1.236, "cd_scale": 0.97, "cm_scale": 1.0, "magnus": True, "magnus_k": 0.198}
    prof = build_native(tmp_path / "Profile.fmu", start_values=params, table=table,
                        profile=ProfileInfo("Rink 2", "2026-11-14T10:00:00Z", params)).path
    plain = build_native(tmp_path / "Plain.fmu").path
    md = zipfile.ZipFile(prof).read("modelDescription.xml").decode()
    assert "Rink 2" in md and "2026-11-14" in md and "1.236" in md and "magnus_k" in md
    slaves = []
    for path in (plain, prof):
        out = tmp_path / path.stem
        zipfile.ZipFile(path).extractall(out)
        desc = read_model_description(str(out))
        s = FMU2Slave(guid=desc.guid, unzipDirectory=str(out), modelIdentifier="PuckFlight",
                      instanceName=path.stem)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        slaves.append(s)
    vr = [21, 22, 23]
    for k in range(300):
        for s in slaves:
            s.doStep(currentCommunicationPoint=k * 0.001, communicationStepSize=0.001)
    from puckapp.physics import ModelParams, Stop, launch_from_angles, simulate

    launch = launch_from_angles(30.0, 7.0, 0.0, 20.0, 25.0, (0.0, 0.0, 0.0127))
    for s, p in ((slaves[0], ModelParams()), (slaves[1], ModelParams(coefficients=table, **params))):
        ref = simulate(launch, p, Stop(time=0.3)).position
        assert np.abs(np.array(s.getReal(vr)) - np.array(ref)).max() <= 1e-6
    state = slaves[1].getFMUState()
    with pytest.raises(FMICallException):
        slaves[0].setFMUState(state)
    for s in slaves:
        s.terminate()
        s.freeInstance()


def test_the_cli_builds_the_native_kind_by_default(tmp_path):
    out = tmp_path / "P.fmu"
    r = subprocess.run([sys.executable, "-m", "puckapp", "fmu", "build", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "native" in r.stdout and "binaries/linux64" in r.stdout
    assert "sources/puck_core.c" in zipfile.ZipFile(out).namelist()
    bad = subprocess.run([sys.executable, "-m", "puckapp", "fmu", "build", "--kind", "python",
                          "--coefficients", "x.csv", "--out", str(tmp_path / "Q.fmu")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr
