"""A release a facility can install (issue 23): `python -m build` makes a wheel and an sdist; the wheel,
installed into a fresh virtual environment outside the checkout, runs the demo and builds the FMU from
any folder; one version everywhere; the licences travel with it."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tarfile
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(cmd: list[str], cwd: Path, timeout: float = 600, env: dict | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, f"{cmd} exited {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    """The wheel and sdist that `python -m build` makes from this checkout."""
    pytest.importorskip("build", reason="the 'build' package is in the test extra")
    out = tmp_path_factory.mktemp("dist")
    _run([sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)], cwd=out)
    return out


@pytest.fixture(scope="module")
def installed(dist, tmp_path_factory) -> Path:
    """A fresh venv (it sees this interpreter's site-packages for the dependencies, so no download)
    with the wheel installed into it; returns its bin/ (Scripts/ on Windows) folder."""
    env_dir = tmp_path_factory.mktemp("venv")
    venv.EnvBuilder(system_site_packages=True, with_pip=True, symlinks=os.name != "nt").create(env_dir)
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    wheel = next(dist.glob("puckapp-*.whl"))
    _run([str(bindir / "python"), "-m", "pip", "install", "--no-deps", "--no-compile", "--quiet",
          "--disable-pip-version-check", str(wheel)], cwd=env_dir)
    return bindir


def _clean_env() -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PUCKAPP")}
    env.pop("PYTHONPATH", None)
    return env


def test_build_makes_a_wheel_and_an_sdist_with_the_licences(dist):
    wheel = next(dist.glob("puckapp-*.whl"))
    sdist = next(dist.glob("puckapp-*.tar.gz"))
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
    for lic in ("LICENSE", "THIRD_PARTY_NOTICES.md"):
        assert any(re.search(rf"\.dist-info/(licenses/)?{lic}$", n) for n in names), lic
    assert sum("share/puckapp/sessions/demo/captures/" in n for n in names) == 160
    assert any(n.endswith("share/puckapp/sessions/demo/manifest.json") for n in names)
    with tarfile.open(sdist) as t:
        members = t.getnames()
    for f in ("LICENSE", "THIRD_PARTY_NOTICES.md", "CHANGELOG.md", "sessions/demo/manifest.json"):
        assert any(m.endswith("/" + f) for m in members), f


def test_the_installed_wheel_runs_from_any_folder(installed, tmp_path):
    """Outside the checkout: --version equals the metadata, the demo writes every report into R/,
    and the FMU builds, carrying the same version."""
    py, exe = installed / "python", installed / "puckapp"
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = _clean_env()
    where = _run([str(py), "-c", "import puckapp, importlib.metadata as m; "
                  "print(puckapp.__file__); print(m.version('puckapp')); print(puckapp.__version__)"],
                 cwd=work, env=env).stdout.split()
    assert not Path(where[0]).resolve().is_relative_to(ROOT), f"imported the checkout, not the wheel: {where[0]}"
    assert where[1] == where[2]
    version = _run([str(exe), "--version"], cwd=work, env=env).stdout.strip()
    assert version == f"puckapp {where[1]}"

    reports = work / "R"
    proc = _run([str(exe), "demo", "--data", str(work / "D"), "--out", str(reports) + "/", "--json"],
                cwd=work, env=env)
    summary = json.loads(proc.stdout)
    assert summary["outcomes"]["ok"] > 100
    pdfs = sorted(p.name for p in reports.glob("*.pdf"))
    assert len(pdfs) >= 6, pdfs   # two players x (player, staff) + two session summaries
    assert not list(work.glob("*.pdf")), "a report was written beside R/, not into it"

    fmu = work / "X.fmu"
    _run([str(exe), "fmu", "build", "--out", str(fmu)], cwd=work, env=env)
    with zipfile.ZipFile(fmu) as z:
        md = z.read("modelDescription.xml").decode()
        licence = z.read("documentation/LICENSE.txt").decode()
    assert "MIT License" in licence and "BSD" in licence   # puckapp's own and the FMI headers' notice
    assert re.search(r'\bversion="([^"]+)"', md.split("<fmiModelDescription", 1)[1]).group(1) == where[1]
    assert f"puckapp {where[1]}" in md
