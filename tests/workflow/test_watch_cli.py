"""`puckapp watch` as a capture PC runs it: a separate process, files landing in its folder, stopped
with SIGINT or SIGTERM. Waits are on conditions (generous timeouts), never on durations."""

from __future__ import annotations

import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from puckapp.cli.main import main
from puckapp.store import list_shots, open_store

REPO = Path(__file__).resolve().parents[2]
DEMO = REPO / "sessions" / "demo" / "captures"
ENV = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
ARGS = ["--session", "1", "--player", "Alex Tremblay", "--shot-type", "wrist", "--target", "near"]

# Runs `puckapp watch` with an import that pauses at a stage of add_shot (see store/shots.py).
PAUSING = r"""
import sys, time
sys.path.insert(0, {repo!r})
from puckapp.store import shots
stage = sys.argv[1]
def hook(at):
    if at == stage:
        print("AT", at, flush=True)
        time.sleep(1.5)
shots._test_hook = hook
from puckapp.cli.main import main
raise SystemExit(main(sys.argv[2:]))
"""


class Watch:
    """A running `puckapp watch` whose stdout / stderr lines are collected as they come."""

    def __init__(self, argv: list[str]) -> None:
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env=ENV, cwd=REPO)
        self.out: list[str] = []
        self.err: list[str] = []
        self._threads = [threading.Thread(target=self._read, args=(s, dst), daemon=True)
                         for s, dst in ((self.proc.stdout, self.out), (self.proc.stderr, self.err))]
        for t in self._threads:
            t.start()

    @staticmethod
    def _read(stream, dst: list[str]) -> None:
        for line in stream:
            dst.append(line.rstrip("\n"))

    def until(self, cond, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while not cond():
            if self.proc.poll() is not None and not cond():
                time.sleep(0.2)  # let the readers catch up
                if cond():
                    return
                raise AssertionError(f"watch ended ({self.proc.returncode}): {self.out} {self.err}")
            if time.monotonic() > end:
                raise AssertionError(f"condition not met: {self.out} {self.err}")
            time.sleep(0.02)

    def outcomes(self) -> list[dict]:
        return [json.loads(line) for line in self.out if line.startswith("{")]

    def stop(self, sig: int = signal.SIGINT) -> int:
        self.proc.send_signal(sig)
        code = self.proc.wait(60)
        for t in self._threads:
            t.join(10)
        return code


@pytest.fixture
def data(tmp_path, capsys):
    d = tmp_path / "data"
    assert main(["--data", str(d), "player", "add", "Alex Tremblay", "--hand", "L"]) == 0
    assert main(["--data", str(d), "session", "new", "--date", "2026-11-14", "--reference-marker", "REF",
                 "--target", "near:2,6,0.76"]) == 0
    capsys.readouterr()
    folder = tmp_path / "incoming"
    folder.mkdir()
    return d, folder


def watch(d: Path, folder: Path, *extra: str) -> Watch:
    return Watch([sys.executable, "-m", "puckapp", "watch", str(folder), *ARGS, "--data", str(d),
                  "--settle", "0.3", "--poll", "0.05", "--json", *extra])


def store_is_whole(d: Path) -> list:
    """Every shot row has its capture copy, no copy lacks a row, no temp file is left, the DB is sound."""
    with open_store(d) as store:
        shots = list_shots(store)
        assert store.conn.execute("PRAGMA integrity_check").scalar() == "ok"
        files = {p.name for p in store.captures_dir.iterdir()} if store.captures_dir.exists() else set()
        names = {Path(s.capture_file).name for s in shots}
        assert files == names | {n + ".assign.json" for n in names}, files  # each capture and its assignment
        return shots


def test_a_capture_written_in_two_parts_is_retried_and_ends_as_one_ok_shot(data):
    d, folder = data
    src = next(DEMO.glob("s1_alex_wrist_near_02.tsv"))
    lines = src.read_bytes().splitlines(keepends=True)
    w = watch(d, folder)
    try:
        w.until(lambda: any("watching" in e for e in w.err))
        target = folder / "take_07.tsv"
        target.write_bytes(b"".join(lines[: len(lines) // 2]))
        w.until(lambda: len(w.outcomes()) >= 1)
        first = w.outcomes()[0]
        assert (first["status"], first["final"], first["shot_id"]) == ("error", False, None)
        assert first["file"] == str(target) and "take_07.tsv" in first["reasons"][0]
        with open(target, "ab") as fh:
            fh.write(b"".join(lines[len(lines) // 2:]))
        w.until(lambda: len(w.outcomes()) >= 2)
    finally:
        code = w.stop(signal.SIGINT)
    assert code == 0, w.err
    second = w.outcomes()[1]
    assert second["status"] == "ok" and second["shot_id"] == 1 and second["reasons"] == []
    assert {"file", "status", "shot_id", "reasons"} <= set(second)
    assert (second["player"], second["shot_type"], second["target"], second["session"]) == (
        "Alex Tremblay", "wrist", "near", 1)
    assert len(w.outcomes()) == 2  # the failure was reported once, the success once
    (shot,) = store_is_whole(d)
    assert (shot.status, shot.original_name) == ("ok", "take_07.tsv")


def test_the_backlog_is_imported_unless_skip_existing(data, capsys):
    d, folder = data
    a, b, c = sorted(DEMO.glob("s1_alex_wrist_near_0[1-3]*"))
    for f in (a, b):
        shutil.copy(f, folder / f.name)
    assert main(["--data", str(d), "import", str(folder / a.name), *ARGS]) == 0  # a is in the store already
    capsys.readouterr()
    w = watch(d, folder, "--skip-existing")
    try:
        w.until(lambda: any("watching" in e for e in w.err))
        assert any("1 capture file(s)" in e and "skipped (--skip-existing)" in e and b.name in e for e in w.err)
        shutil.copy(c, folder / c.name)
        w.until(lambda: len(w.outcomes()) >= 1)
    finally:
        assert w.stop(signal.SIGTERM) == 0
    assert [(Path(o["file"]).name, o["status"]) for o in w.outcomes()] == [(c.name, "ok")]
    assert sorted(s.original_name for s in store_is_whole(d)) == sorted([a.name, c.name])
    # watching again without --skip-existing: the file left over is the backlog, imported first
    w = watch(d, folder)
    try:
        w.until(lambda: len(w.outcomes()) >= 1)
        assert any("1 capture file(s)" in e and "importing them first" in e for e in w.err)
    finally:
        assert w.stop(signal.SIGINT) == 0
    assert [(Path(o["file"]).name, o["status"]) for o in w.outcomes()] == [(b.name, "ok")]
    assert len(store_is_whole(d)) == 3


@pytest.mark.parametrize("stage", ["copied", "inserted"])
def test_sigterm_during_an_import_leaves_no_half_shot_and_exits_0(data, tmp_path, stage):
    d, folder = data
    script = tmp_path / "pausing.py"
    script.write_text(PAUSING.format(repo=str(REPO)))
    w = Watch([sys.executable, str(script), stage, "watch", str(folder), *ARGS, "--data", str(d),
               "--settle", "0.3", "--poll", "0.05", "--json"])
    try:
        w.until(lambda: any("watching" in e for e in w.err))
        src = next(DEMO.glob("s1_alex_wrist_near_01.c3d"))
        shutil.copy(src, folder / src.name)
        w.until(lambda: f"AT {stage}" in w.out)
    finally:
        code = w.stop(signal.SIGTERM)  # arrives while the import is paused half-way
    assert code == 0, w.err
    assert any("SIGTERM" in e for e in w.err)
    shots = store_is_whole(d)
    # the import that was under way finished completely before the process stopped
    assert [s.original_name for s in shots] == ["s1_alex_wrist_near_01.c3d"]
    assert [o["status"] for o in w.outcomes()] == ["ok"]
    with sqlite3.connect(d / "puckapp.sqlite3") as conn:
        assert conn.execute("SELECT count(*) FROM audit_log WHERE action = 'shot.import'").fetchone()[0] == 1


@pytest.mark.parametrize("argv, message", [
    (["--session", "9", "--player", "Alex Tremblay", "--shot-type", "wrist", "--target", "near"], "no session 9"),
    (["--session", "1", "--player", "Nobody", "--shot-type", "wrist", "--target", "near"], "no player named 'Nobody'"),
    (["--session", "1", "--player", "Alex Tremblay", "--shot-type", "wrist", "--target", "far"],
     "session 1 has no target 'far'"),
    (ARGS + ["--settle", "0"], "settle time must be between"),
])
def test_bad_watch_input_is_one_line_exit_2(data, capsys, argv, message):
    d, folder = data
    code = main(["watch", str(folder), *argv, "--data", str(d)])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1, err
    code = main(["watch", str(folder / "missing"), *ARGS, "--data", str(d)])
    err = capsys.readouterr().err
    assert code == 2 and "not a folder" in err
