"""The examples with the native PuckFlight: the SSP in fmpy and libcosim to the landing, and ecos (the
Vico/OSP command-line host, ecospy's native binary) running the native FMU without Python."""

from __future__ import annotations

import csv
import os
import shutil
import stat
import subprocess
from pathlib import Path

import pytest


@pytest.fixture(scope="module")
def native_examples(tmp_path_factory) -> Path:
    from puckapp.cli.main import main

    folder = tmp_path_factory.mktemp("examples_native")
    assert main(["fmu", "examples", "--dir", str(folder)]) == 0
    return folder


def test_the_ssp_declares_its_units_and_runs_past_the_landing_in_fmpy(native_examples):
    import zipfile
    import xml.etree.ElementTree as ET

    from fmpy.ssp.simulation import simulate_ssp

    ssp = native_examples / "puck_wind.ssp"
    ssd = ET.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    declared = {u.get("name") for u in ssd.findall("ssd:Units/ssc:Unit", ns)}
    used = {r.get("unit") for r in ssd.iter(f"{{{ns['ssc']}}}Real") if r.get("unit")}
    assert used and used <= declared
    stop = float(ssd.find("ssd:DefaultExperiment", ns).get("stopTime"))
    rows = simulate_ssp(str(ssp), stop_time=stop, step_size=0.001)
    last = rows[-1]
    print(f"puck_wind.ssp in fmpy: lands at {last['puck.impact_time']:.6f} s, stop time {stop:g} s")
    assert bool(last["puck.hit_ice"]) and 1.1 < last["puck.impact_time"] < stop


def test_the_osp_structure_runs_to_the_landing_in_libcosim(native_examples):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_osp_config_file(str(native_examples / "osp"))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.simulate_until(1_200_000_000)
    puck = ex.slave_index_from_instance_name("puck")
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(puck)}
    impact = obs.last_real_values(puck, [vr["impact_time"]])[0]
    print(f"OSP system in libcosim: lands at {impact:.6f} s")
    assert 1.0 < impact < 1.2


def _ecos() -> tuple[Path, Path]:
    """ecospy's native ecos CLI (the test extra installs ecospy; it needs libtbb.so.12)."""
    try:
        import ecospy  # noqa: F401  (loads libecosc.so: fails without libtbb12)
    except ModuleNotFoundError:
        pytest.fail("ecospy is missing: python -m pip install -e '.[test]'")
    except OSError as exc:
        if shutil.which("apt-get"):
            pytest.fail(f"ecospy cannot load its library ({exc}): apt-get install libtbb12")
        pytest.skip(f"ecospy's library needs libtbb12, and there is no package manager ({exc})")
    import importlib.util

    binaries = Path(importlib.util.find_spec("ecospy").origin).parent / "binaries"
    return binaries / "ecos", binaries


def test_ecos_runs_the_native_fmu_without_python(native_examples, tmp_path):
    exe, libdir = _ecos()
    runner = tmp_path / "ecos"
    shutil.copy2(exe, runner)  # the wheel installs it without the executable bit
    runner.chmod(runner.stat().st_mode | stat.S_IXUSR)
    fmu = native_examples / "osp" / "PuckFlight.fmu"
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "LD_LIBRARY_PATH": str(libdir)}
    from fmpy import simulate_fmu

    ref = simulate_fmu(str(fmu), stop_time=1.1, output_interval=0.001)[-1]
    for k in range(3):
        out = tmp_path / f"run{k}"
        out.mkdir()
        r = subprocess.run([str(runner), "simulate", "--path", str(fmu), "--stopTime", "1.1", "--stepSize", "0.001"],
                           cwd=out, capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        rows = list(csv.reader(open(next(out.glob("*.csv")))))
        head = [c.strip() for c in rows[0]]
        last = dict(zip(head, (c.strip() for c in rows[-1])))
        impact = float(last["instance::impact_time[REAL]"])
        distance = float(last["instance::distance[REAL]"])
        print(f"ecos run {k}: impact_time {impact:.6f} s, distance {distance:.4f} m")
        # ecos writes 6 decimals
        assert abs(impact - ref["impact_time"]) < 1e-6 and abs(distance - ref["distance"]) < 1e-6


def test_ecos_runs_the_ssp_to_the_landing(native_examples, tmp_path):
    """The SSP in ecos under env -i: native PuckFlight, and the Python WindSource whose wrapper finds
    its Python's home from libpython (dladdr)."""
    exe, libdir = _ecos()
    runner = tmp_path / "ecos"
    shutil.copy2(exe, runner)
    runner.chmod(runner.stat().st_mode | stat.S_IXUSR)
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "LD_LIBRARY_PATH": str(libdir)}
    r = subprocess.run([str(runner), "simulate", "--path", str(native_examples / "puck_wind.ssp"),
                        "--stopTime", "1.2", "--stepSize", "0.001"],
                       cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    rows = list(csv.reader(open(next(tmp_path.glob("*.csv")))))
    last = dict(zip((c.strip() for c in rows[0]), (c.strip() for c in rows[-1])))
    impact = float(last["puck::impact_time[REAL]"])
    print(f"puck_wind.ssp in ecos: lands at {impact:.6f} s")
    assert 1.1 < impact < 1.2
