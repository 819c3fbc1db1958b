"""Shared fixtures of the TUI tests: a store in tmp_path, the demo captures, waiting for workers."""

from __future__ import annotations

import asyncio
import importlib.util
import inspect
import shutil
from pathlib import Path

import pytest
from textual.worker import WorkerState

from puckapp.store import TargetSpec, add_player, create_session

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "sessions" / "demo" / "captures"
TODAY = "2026-01-15"  # fixed "today" for the new-session form: no clock in tests


def _have_import() -> bool:
    try:
        return (importlib.util.find_spec("puckapp.store.importer") is not None
                and importlib.util.find_spec("puckapp.capture.analyze") is not None)
    except ModuleNotFoundError:
        return False


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem):
    """Run `async def` tests with asyncio.run (no asyncio pytest plugin is installed)."""
    if inspect.iscoroutinefunction(pyfuncitem.obj):
        args = {name: pyfuncitem.funcargs[name] for name in pyfuncitem._fixtureinfo.argnames}
        asyncio.run(pyfuncitem.obj(**args))
        return True
    return None


needs_import = pytest.mark.skipif(not (_have_import() and DEMO.is_dir()),
                                  reason="puckapp.store.importer / puckapp.capture.analyze or "
                                         "sessions/demo/captures not there yet")


async def idle(app, pilot, timeout: float = 20.0) -> None:
    """Wait until the app's own workers are done (DirectoryTree's `_loader` never finishes, nor
    does watch mode's loop while watching)."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while loop.time() < end:
        busy = [w for w in app.workers if w.group not in ("_loader", "watch")
                and w.state in (WorkerState.PENDING, WorkerState.RUNNING)]
        if not busy:
            break
        await asyncio.sleep(0.02)
    else:
        raise AssertionError(f"workers still running after {timeout} s: {busy}")
    await pilot.pause()


async def until(pilot, condition, timeout: float = 10.0, step: float = 0.02) -> float:
    """Poll `condition()` until true; returns the seconds it took (AssertionError on timeout)."""
    loop = asyncio.get_running_loop()
    start = loop.time()
    while not condition():
        if loop.time() - start > timeout:
            raise AssertionError("condition not met in time")
        await pilot.pause(step)
    return loop.time() - start


def demo_files(pattern: str) -> list[Path]:
    return sorted(DEMO.glob(pattern))


@pytest.fixture
def core(tmp_path):
    from puckapp.tui.core import Core

    c = Core.open(tmp_path / "data")
    yield c
    c.close()


@pytest.fixture
def seeded(core):
    """One left-handed player and one session with the demo's near target (reference marker REF)."""
    add_player(core.store, "Alex Tremblay", "L")
    create_session(core.store, date="2026-11-14", facility="Demo rink", temperature_c=0.4,
                   humidity_pct=41.0, pressure_pa=101200.0, air_density=1.2883, reference_marker="REF",
                   targets=[TargetSpec("near", (2.0, 6.0, 0.76)), TargetSpec("far", (2.0, 13.5, 0.76))])
    return core


@pytest.fixture
def captures_dir(tmp_path):
    """A folder called `captures` holding three demo captures (one per format)."""
    d = tmp_path / "captures"
    d.mkdir()
    for f in demo_files("s1_alex_wrist_near_0[1-3].*"):
        shutil.copy(f, d / f.name)
    return d


@pytest.fixture
def imported(seeded):
    """seeded plus the nine wrist/near and two slap/near demo shots of Alex (session 1)."""
    from puckapp.store.importer import import_captures

    import_captures(seeded.store, demo_files("s1_alex_wrist_near_0*"), session_id=1, player="Alex Tremblay",
                    shot_type="wrist", target="near")
    import_captures(seeded.store, demo_files("s1_alex_slap_near_0[1-2]*"), session_id=1,
                    player="Alex Tremblay", shot_type="slap", target="near")
    return seeded


def make_app(core, tmp_path: Path | None = None, **kw):
    from puckapp.tui.app import PuckApp

    kw.setdefault("today", TODAY)
    kw.setdefault("start_dir", Path("captures"))
    kw.setdefault("report_dir", (tmp_path / "reports") if tmp_path else Path("reports"))
    kw.setdefault("watch_poll_s", 0.05)
    kw.setdefault("watch_settle_s", 0.3)  # short, so watch tests run quickly; readiness is still by settle time
    return PuckApp(core, **kw)
