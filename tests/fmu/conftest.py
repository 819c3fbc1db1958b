"""FMUs built once per test session (both binaries), and a driver fixture (tests/fmu/fmu_helpers.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from fmu_helpers import Driver, has_compiler


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    """PuckFlight.fmu as `puckapp fmu build` makes it (puckapp's binary where a compiler exists)."""
    from puckapp.cli.fmu_cmd import build_fmu

    return build_fmu(tmp_path_factory.mktemp("fmu") / "PuckFlight.fmu")


@pytest.fixture(scope="session")
def stock_fmu_path(tmp_path_factory) -> Path:
    """The same FMU with pythonfmu 0.7's binary: the slave alone must keep hosts alive there too."""
    from puckapp.cli.fmu_cmd import build_fmu

    return build_fmu(tmp_path_factory.mktemp("fmu_stock") / "PuckFlight.fmu", wrapper="pythonfmu")


@pytest.fixture(scope="session")
def own_fmu_path(fmu_path) -> Path:
    """The FMU with puckapp's binary; skipped where it cannot be compiled."""
    if not has_compiler():
        pytest.skip("needs a C compiler on linux x86_64 for puckapp's FMU binary")
    return fmu_path


@pytest.fixture(scope="session", params=["puckapp", "pythonfmu"])
def any_fmu_path(request) -> Path:
    """Both binaries: each host-crash reproduction runs against each."""
    return request.getfixturevalue("own_fmu_path" if request.param == "puckapp" else "stock_fmu_path")


@pytest.fixture(scope="session")
def fmu_dir(fmu_path, tmp_path_factory) -> Path:
    from fmpy import extract

    return Path(extract(str(fmu_path), unzipdir=str(tmp_path_factory.mktemp("fmu_unzipped"))))


@pytest.fixture()
def driver(fmu_dir):
    made = []

    def make(**kw) -> Driver:
        d = Driver(fmu_dir, **kw)
        made.append(d)
        return d

    yield make
    for d in made:
        d.close()
