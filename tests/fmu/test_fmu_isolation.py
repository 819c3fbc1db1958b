"""Embedded code is isolated: two builds with different physics in one process each give their own
answer, a host's own puckapp is neither used nor disturbed, sys.path is restored, and the FMU
imports nothing beyond numpy and scipy."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from fmu_helpers import reference, run_host

MOON = 1.62


@pytest.fixture(scope="module")
def moon_fmu(tmp_path_factory) -> Path:
    """PuckFlight built from a copied puckapp tree whose gravity is the Moon's."""
    import puckapp

    from puckapp.cli.fmu_cmd import build_fmu

    tree = tmp_path_factory.mktemp("moon_tree") / "puckapp"
    src = Path(puckapp.__file__).resolve().parent
    shutil.copytree(src, tree, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "tui", "report"))
    model = tree / "physics" / "model.py"
    text = model.read_text()
    assert "GRAVITY = 9.81" in text
    model.write_text(text.replace("GRAVITY = 9.81", f"GRAVITY = {MOON}"))
    return build_fmu(tmp_path_factory.mktemp("moon") / "PuckFlight.fmu", package_dir=tree)


def test_two_builds_with_different_physics_in_one_process_each_give_their_own_answer(fmu_path, moon_fmu):
    from fmpy import read_model_description

    assert read_model_description(str(fmu_path)).guid != read_model_description(str(moon_fmu)).guid
    out = run_host("""
import sys
import puckapp.physics.model as host_model  # the host uses puckapp itself
from puckapp.physics import simulate
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path_before = list(sys.path)
slaves = []
for i, fmu in enumerate(sys.argv[1:3]):
    d = extract(fmu)
    md = read_model_description(d)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="PuckFlight", instanceName=f"p{i}")
    s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    slaves.append((s, vr))
t = 0.0
for _ in range(300):  # interleaved: both live in the process at once
    for s, vr in slaves:
        s.doStep(t, 0.001)
    t += 0.001
for s, vr in slaves:
    print("Z", repr(s.getReal([vr["z"]])[0]))
    s.terminate(); s.freeInstance()
import puckapp.capture  # the host's own package still imports its other parts
print("host gravity", host_model.GRAVITY, "from", puckapp.__file__)
print("path restored", sys.path == path_before)
print("packages", sorted({m.split(".")[0] for m in sys.modules if m.startswith("puckflight_")}))
""", fmu_path, moon_fmu)
    z_earth, z_moon = (float(l.split()[1]) for l in out.stdout.splitlines() if l.startswith("Z "))
    ref_earth, _, _ = reference({})
    ref_moon, _, _ = reference({}, gravity=MOON)
    assert abs(z_earth - ref_earth.position[2]) < 1e-6
    assert abs(z_moon - ref_moon.position[2]) < 1e-6
    assert z_moon - z_earth > 0.3  # (9.81 - 1.62) / 2 * 0.3^2 = 0.37 m higher
    assert "host gravity 9.81" in out.stdout and "/resources/" not in out.stdout.split("from ")[1]
    assert "path restored True" in out.stdout
    packages = out.stdout.split("packages ")[1]
    assert packages.count("puckflight_") == 2


def test_the_fmu_imports_only_numpy_and_scipy(fmu_path):
    """In a process that never imported puckapp, running the FMU adds its own package and nothing else
    outside the standard library beyond what numpy and scipy bring."""
    out = run_host("""
import sys
from fmpy import simulate_fmu
import numpy, scipy.integrate, scipy.interpolate, scipy.spatial.transform  # what the physics needs
before = set(sys.modules)
path_before = list(sys.path)
r = simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=0.001)
new = {m.split(".")[0] for m in set(sys.modules) - before}
foreign = sorted(n for n in new if n not in sys.stdlib_module_names and not n.startswith("_")
                 and not n.lower().startswith("puckflight_")
                 and n not in ("numpy", "scipy", "fmpy", "lxml"))  # the last two: the host's own
print("y", r[-1]["y"])
print("foreign", foreign)
print("puckapp" in sys.modules, "pythonfmu" in sys.modules, sys.path == path_before)
""", fmu_path, cwd=fmu_path.parent)
    assert float(out.stdout.split("y ")[1].split()[0]) > 1.0
    assert "foreign []" in out.stdout
    assert "False False True" in out.stdout
