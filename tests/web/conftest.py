"""Fixtures of the display's tests: a small store (demo captures), a `puckapp display` process, a browser.

The browser is Debian's Chromium driven by Playwright (its own browser download cannot be reached):
the tests skip only when no chromium binary is found and no package manager could install one.
Screenshots go to $PUCKAPP_SCREENSHOTS if set, else to the run's pytest temp folder
(<basetemp>/display-screenshots); the path is printed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CAPTURES = ROOT / "sessions" / "demo" / "captures"
HOSTILE = "<img src=x onerror=alert(1)>"
PLAYERS = (("Alex Tremblay", "L"), ("Sam Okafor", "R"), (HOSTILE, "L"))
ALEX_FILES = ("s1_alex_wrist_near_01.c3d", "s1_alex_wrist_near_02.tsv", "s1_alex_wrist_near_03.csv",
              "s1_alex_wrist_near_05.tsv")
START_TIMEOUT_S = 90.0


def puckapp(*args: str, check: bool = True, timeout: float = 180.0) -> subprocess.CompletedProcess:
    """`puckapp ARGS` in another process (as staff would run it beside the display)."""
    proc = subprocess.run([sys.executable, "-m", "puckapp", *args], capture_output=True, text=True,
                          timeout=timeout)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


@pytest.fixture(scope="session")
def store_template(tmp_path_factory) -> Path:
    """A data dir: three players (one named with markup), session 1 (the demo's targets) and four of
    Alex's wrist shots at the near target."""
    from puckapp.store import TargetSpec, add_player, create_session, open_store
    from puckapp.store.importer import import_captures

    data = tmp_path_factory.mktemp("display_template") / "data"
    with open_store(data) as store:
        for name, hand in PLAYERS:
            add_player(store, name, hand)
        create_session(store, date="2026-11-14", air_density=1.2883, reference_marker="REF",
                       targets=[TargetSpec("near", (2.0, 6.0, 0.76)), TargetSpec("far", (2.0, 13.5, 0.76))])
        outcomes = import_captures(store, [CAPTURES / f for f in ALEX_FILES], session_id=1,
                                   player="Alex Tremblay", shot_type="wrist", target="near")
        assert [o.status for o in outcomes] == ["ok"] * len(ALEX_FILES), [o.message for o in outcomes]
    return data


@pytest.fixture
def data_dir(store_template, tmp_path) -> Path:
    """A fresh copy of the template store for one test."""
    dst = tmp_path / "data"
    shutil.copytree(store_template, dst)
    return dst


class Display:
    """A running `puckapp display` process: its printed URL, base address and token."""

    def __init__(self, proc: subprocess.Popen, url: str) -> None:
        self.proc, self.url = proc, url
        self.base = url.split("/session/")[0].split("?")[0].rstrip("/")
        self.token = url.split("?token=", 1)[1] if "?token=" in url else None


def start_display(data: Path, *args: str) -> Display:
    proc = subprocess.Popen([sys.executable, "-m", "puckapp", "display", "--data", str(data), "--port", "0", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line: list[str] = []
    reader = threading.Thread(target=lambda: line.append(proc.stdout.readline()), daemon=True)
    reader.start()
    reader.join(START_TIMEOUT_S)
    if not line or not line[0].strip():
        proc.kill()
        raise AssertionError(f"puckapp display printed no URL: {proc.stderr.read() if proc.poll() is not None else ''}")
    return Display(proc, line[0].strip())


def stop_display(d: Display) -> tuple[int, str]:
    """SIGTERM, as a service manager stops it: (exit code, stderr)."""
    d.proc.terminate()
    try:
        d.proc.wait(30)
    except subprocess.TimeoutExpired:
        d.proc.kill()
        d.proc.wait(5)
    return d.proc.returncode, d.proc.stderr.read()


@pytest.fixture
def display(data_dir) -> Iterator[Display]:
    """`puckapp display --session 1` on the test's store, on a free loopback port."""
    d = start_display(data_dir, "--session", "1")
    yield d
    stop_display(d)


def chromium_path() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    if any(shutil.which(pm) for pm in ("apt-get", "dnf", "yum", "apk", "pacman", "zypper", "brew")):
        pytest.fail("chromium is not installed but a package manager is: install it (apt-get install chromium)")
    pytest.skip("no chromium binary and no package manager to install one")


@pytest.fixture(scope="session")
def browser():
    """Debian's Chromium, headless, through Playwright (--no-sandbox: the tests may run as root)."""
    exe = chromium_path()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, headless=True, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture(scope="session")
def screenshot_dir(tmp_path_factory) -> Path:
    env = os.environ.get("PUCKAPP_SCREENSHOTS", "").strip()
    path = Path(env) if env else tmp_path_factory.getbasetemp() / "display-screenshots"
    path.mkdir(parents=True, exist_ok=True)
    return path


def wait_until(fn, timeout_s: float, step_s: float = 0.05):
    """fn() until it returns something truthy, or AssertionError after timeout_s."""
    end = time.monotonic() + timeout_s
    while True:
        got = fn()
        if got:
            return got
        if time.monotonic() > end:
            raise AssertionError(f"not within {timeout_s} s")
        time.sleep(step_s)
