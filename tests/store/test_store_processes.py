"""Multi-process behaviour: an import killed with SIGKILL, concurrent imports, a read-only data dir.

The worker processes run tests/store's small scripts written to tmp_path; they pause at an import
stage through puckapp.store.shots._test_hook (no environment switch in production code).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from puckapp.store import LATEST_VERSION, TargetSpec, add_player, cleanup_captures, create_session, list_shots, open_store

REPO = Path(__file__).resolve().parents[2]

WORKER = r"""
import sys, time
sys.path.insert(0, {repo!r})
from puckapp.errors import PuckappError
from puckapp.store import add_shot, open_store
from puckapp.store import shots

data, stage, pause = sys.argv[1], sys.argv[2], float(sys.argv[3])
captures = sys.argv[4:]

def hook(at):
    if at == stage:
        print("AT", at, time.time(), flush=True)
        time.sleep(pause)

shots._test_hook = hook
with open_store(data) as store:
    for cap in captures:
        try:
            sid = add_shot(store, player="Ann", session_id=1, shot_type="wrist", target="near",
                           capture_path=cap, analysis={{"launch": {{"speed_m_s": 25.0}}, "format": "c3d"}},
                           model_options={{"magnus": False}})
        except PuckappError as exc:
            print("ERR", exc, flush=True)
            sys.exit(2)
        print("ID", sid, time.time(), flush=True)
"""


@pytest.fixture
def setup(tmp_path: Path) -> tuple[Path, Path]:
    data = tmp_path / "data"
    with open_store(data) as store:
        add_player(store, "Ann", "L")
        create_session(store, date="2024-01-31", targets=[TargetSpec("near", (2, 7.5, 0.76))])
    script = tmp_path / "worker.py"
    script.write_text(WORKER.format(repo=str(REPO)))
    return data, script


def _cap(tmp_path: Path, name: str, content: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(content)
    return path


def _start(script: Path, data: Path, stage: str, pause: float, *caps: Path) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, str(script), str(data), stage, str(pause), *map(str, caps)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("stage", ["copied", "inserted", "renamed"])
def test_sigkill_mid_import_leaves_consistent_store(setup: tuple[Path, Path], tmp_path: Path, stage: str) -> None:
    data, script = setup
    cap = _cap(tmp_path, "trial.c3d", b"capture-bytes" * 500)
    proc = _start(script, data, stage, 60.0, cap)
    line = proc.stdout.readline()  # type: ignore[union-attr]
    assert line.startswith(f"AT {stage}"), proc.stderr.read()  # type: ignore[union-attr]
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL

    with open_store(data) as store:
        assert store.conn.execute("PRAGMA integrity_check").scalar() == "ok"
        assert list_shots(store) == []  # no half-written row
        assert not store.conn.in_transaction
    # A later import of the same capture succeeds and leaves exactly one copy plus the dead temp.
    proc2 = _start(script, data, "none", 0.0, cap)
    out, err = proc2.communicate(timeout=30)
    assert proc2.returncode == 0, err
    with open_store(data) as store:
        (shot,) = list_shots(store)
        assert (data / shot.capture_file).read_bytes() == cap.read_bytes()
        cleanup_captures(store, stale_after_s=0)
        assert os.listdir(store.captures_dir) == [Path(shot.capture_file).name]


def test_second_importer_waits_for_the_first(setup: tuple[Path, Path], tmp_path: Path) -> None:
    data, script = setup
    a = _start(script, data, "inserted", 1.5, _cap(tmp_path, "a.c3d", b"A"))
    line = a.stdout.readline()  # type: ignore[union-attr]
    assert line.startswith("AT inserted"), a.stderr.read()  # type: ignore[union-attr]
    a_paused_at = float(line.split()[2])
    b = _start(script, data, "none", 0.0, _cap(tmp_path, "b.c3d", b"B"))
    out_b, err_b = b.communicate(timeout=60)
    out_a, err_a = a.communicate(timeout=60)
    assert a.returncode == 0 and b.returncode == 0, err_a + err_b
    a_id, b_id = int(out_a.split()[1 + out_a.split().index("ID")]), int(out_b.split()[1])
    b_done = float(out_b.split()[2])
    assert (a_id, b_id) == (1, 2)
    assert b_done >= a_paused_at + 1.4  # B blocked on the write lock instead of failing
    with open_store(data) as store:
        assert sorted(s.original_name for s in list_shots(store)) == ["a.c3d", "b.c3d"]


def test_parallel_imports_all_succeed(setup: tuple[Path, Path], tmp_path: Path) -> None:
    data, script = setup
    procs = [_start(script, data, "none", 0.0,
                    *[_cap(tmp_path, f"p{p}-{i}.c3d", f"{p}-{i}".encode()) for i in range(4)])
             for p in range(3)]
    for proc in procs:
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
    with open_store(data) as store:
        shots = list_shots(store)
        assert len(shots) == 12 and len({s.capture_sha256 for s in shots}) == 12
        assert sorted(os.listdir(store.captures_dir)) == sorted(Path(s.capture_file).name for s in shots)


def test_same_capture_imported_by_two_processes_at_once(setup: tuple[Path, Path], tmp_path: Path) -> None:
    data, script = setup
    cap = _cap(tmp_path, "same.c3d", b"identical")
    a = _start(script, data, "copied", 1.0, cap)  # both pass the early duplicate check
    b = _start(script, data, "copied", 1.0, cap)
    results = [p.communicate(timeout=60) for p in (a, b)]
    assert sorted([a.returncode, b.returncode]) == [0, 2], results
    loser = results[[a.returncode, b.returncode].index(2)][0]
    assert "capture already imported as shot 1" in loser
    with open_store(data) as store:
        assert len(list_shots(store)) == 1 and len(os.listdir(store.captures_dir)) == 1


FIRST_OPEN = r"""
import sys
sys.path.insert(0, {repo!r})
from puckapp.store import add_player, open_store
with open_store(sys.argv[1]) as store:
    add_player(store, sys.argv[2], "L")
"""


def test_processes_racing_to_create_a_new_database(tmp_path: Path) -> None:
    script = tmp_path / "first_open.py"
    script.write_text(FIRST_OPEN.format(repo=str(REPO)))
    data = tmp_path / "fresh"
    procs = [subprocess.Popen([sys.executable, str(script), str(data), f"p{i}"], stderr=subprocess.PIPE, text=True)
             for i in range(4)]
    for proc in procs:
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
    with open_store(data) as store:
        assert store.schema_version() == LATEST_VERSION
        assert store.conn.execute("SELECT count(*) FROM players").scalar() == 4


# ------------------------------------------------------------------------------ read-only data dir

RO_WORKER = r"""
import os, sys
sys.path.insert(0, {repo!r})
target = sys.argv[1]
probe_dir = target if os.path.isdir(target) else os.path.dirname(target)
try:
    open(os.path.join(probe_dir, "probe"), "w").close()
    print("NOT_ENFORCED")
    sys.exit(0)
except PermissionError:
    pass
import puckapp.cli.main as m
m.COMMAND_MODULES = ("puckapp.cli.store_cmds",)
sys.exit(m.main(sys.argv[2:] + ["--data", target]))
"""


def _drop_dac_override() -> None:
    """In the child before exec: remove CAP_DAC_OVERRIDE/READ_SEARCH so root obeys file modes."""
    if os.geteuid() != 0:
        return
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
        libc.prctl(24, cap, 0, 0, 0)  # PR_CAPBSET_DROP: exec'd root process does not regain it


def _run_ro(tmp_path: Path, target: Path, *argv: str) -> subprocess.CompletedProcess[str]:
    script = tmp_path / "ro_worker.py"
    script.write_text(RO_WORKER.format(repo=str(REPO)))
    return subprocess.run([sys.executable, "-B", str(script), str(target), *argv], capture_output=True,
                          text=True, timeout=60, preexec_fn=_drop_dac_override)


@pytest.mark.parametrize("existing_db", [True, False])
def test_read_only_data_dir(tmp_path: Path, existing_db: bool) -> None:
    # As root, chmod alone does not stop writes, so the worker runs without CAP_DAC_OVERRIDE
    # (and checks that a write really is refused before testing puckapp).
    data = tmp_path / "ro"
    if existing_db:
        open_store(data).close()
    else:
        data.mkdir()
    data.chmod(0o555)
    try:
        res = _run_ro(tmp_path, data, "player", "add", "X", "--hand", "L")
        if res.stdout.strip() == "NOT_ENFORCED":
            pytest.skip("cannot make a directory read-only for this user")
        assert res.returncode == 2
        assert res.stderr == f"puckapp: error: data directory {data} is not writable\n"
        res = _run_ro(tmp_path, data / "sub", "session", "new", "--date", "2024-01-01", "--target", "a:0,0,0")
        assert res.returncode == 2
        assert res.stderr == f"puckapp: error: cannot create data directory {data / 'sub'}: {data} is not writable\n"
    finally:
        data.chmod(0o755)
    if existing_db:
        conn = sqlite3.connect(data / "puckapp.sqlite3")
        assert conn.execute("SELECT count(*) FROM players").fetchone()[0] == 0
        conn.close()

