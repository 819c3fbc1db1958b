"""Watch mode's core: readiness by settle time (on a fake clock), retries, the backlog, the assignment
read when a file arrives, and the partial file replaced when its writer goes on."""

from __future__ import annotations

import os
import shutil
import threading
from pathlib import Path

import pytest

from puckapp.errors import PuckappError
from puckapp.store import TargetSpec, add_player, create_session, list_audit, list_shots, open_store
from puckapp.store.watch import (
    Assignment,
    AssignmentBox,
    FolderWatcher,
    WatchOutcome,
    find_backlog,
    import_watched,
    watch_loop,
)

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo" / "captures"


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def settled(w: FolderWatcher, clock: Clock, dt: float = 1.0) -> list[Path]:
    """Look (the watcher sees the folder as it is now), let dt pass, and look again."""
    w.poll()
    clock.t += dt
    return w.poll()


def touch(path: Path, data: bytes, mtime_ns: int) -> None:
    path.write_bytes(data)
    os.utime(path, ns=(mtime_ns, mtime_ns))


def test_a_file_is_ready_once_size_and_mtime_held_still_for_the_settle_time(tmp_path):
    clock = Clock()
    touch(tmp_path / "old.c3d", b"x" * 10, 1_000)
    w = FolderWatcher(tmp_path, settle_s=1.0, clock=clock)
    f = tmp_path / "new.csv"
    touch(f, b"a" * 5, 2_000)

    def new_ready() -> bool:
        return f in w.poll()
    assert not new_ready()  # first sight
    clock.t += 0.9
    assert not new_ready()
    touch(f, b"a" * 10, 3_000)  # still growing: the settle time starts again
    clock.t += 0.5
    assert not new_ready()
    touch(f, b"b" * 10, 4_000)  # same size, new mtime: still being written
    clock.t += 0.9
    assert not new_ready()  # the change is seen now: the settle time starts from here
    clock.t += 0.9
    assert not new_ready()
    clock.t += 0.2
    # the file present at the start is ready too (the caller decides about the backlog)
    assert w.poll() == [tmp_path / "old.c3d", f]
    (tmp_path / "notes.txt").write_text("not a capture")
    (tmp_path / ".hidden.csv").write_text("temp file of an exporter")
    (tmp_path / "empty.tsv").write_bytes(b"")
    clock.t += 5
    assert [p.name for p in w.poll()] == ["old.c3d", "new.csv"]  # not yet handled: still ready


def test_failures_are_reported_once_and_retried_only_when_the_file_changes(tmp_path):
    clock = Clock()
    w = FolderWatcher(tmp_path, settle_s=0.5, clock=clock)
    f = tmp_path / "cap.tsv"
    touch(f, b"half", 1_000)
    (ready,) = settled(w, clock)
    sig = w.entry(ready).sig
    err = WatchOutcome(str(f), "error", None, ("truncated",), "truncated", final=False)
    assert w.handled(ready, sig, err) is True
    assert settled(w, clock, 60) == []  # unchanged: not retried
    touch(f, b"half and more", 2_000)
    (again,) = settled(w, clock)
    assert w.handled(again, w.entry(again).sig, err) is False  # the same failure is not reported twice
    touch(f, b"half and more, complete", 3_000)
    (third,) = settled(w, clock)
    assert w.handled(third, w.entry(third).sig, WatchOutcome(str(f), "ok", 1)) is True
    assert settled(w, clock, 100) == []
    f.unlink()
    assert w.poll() == [] and w.entries == {}


def test_skipped_files_wait_until_they_change_and_a_missing_folder_is_an_error(tmp_path):
    clock = Clock()
    touch(tmp_path / "a.c3d", b"1", 1_000)
    w = FolderWatcher(tmp_path, settle_s=0.1, skip=[tmp_path / "a.c3d"], clock=clock)
    assert settled(w, clock) == []
    touch(tmp_path / "a.c3d", b"12", 2_000)
    assert settled(w, clock) == [tmp_path / "a.c3d"]
    with pytest.raises(PuckappError, match="not a folder"):
        FolderWatcher(tmp_path / "missing")
    with pytest.raises(PuckappError, match="settle time must be between"):
        FolderWatcher(tmp_path, settle_s=0)


@pytest.fixture
def store(tmp_path):
    with open_store(tmp_path / "data") as s:
        add_player(s, "Alex Tremblay", "L")
        add_player(s, "Sam Okafor", "R")
        create_session(s, date="2026-11-14", reference_marker="REF",
                       targets=[TargetSpec("near", (2.0, 6.0, 0.76)), TargetSpec("far", (2.0, 13.5, 0.76))])
        yield s


ALEX = Assignment(1, "Alex Tremblay", "wrist", "near")


def test_backlog_is_the_files_whose_content_is_not_stored(store, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    a, b = sorted(DEMO.glob("s1_alex_wrist_near_0[12]*"))
    shutil.copy(a, folder / a.name)
    shutil.copy(b, folder / b.name)
    assert [p.name for p in find_backlog(store, folder)] == sorted([a.name, b.name])
    out = import_watched(store, folder / a.name, ALEX)
    assert out.status == "ok" and out.assignment == ALEX
    shutil.copy(a, folder / "renamed.c3d")  # same content under another name: already imported
    assert [p.name for p in find_backlog(store, folder)] == [b.name]
    dup = import_watched(store, folder / "renamed.c3d", ALEX)
    assert (dup.status, dup.shot_id) == ("duplicate", out.shot_id)


def test_a_file_that_goes_on_after_its_import_replaces_the_partial_shot(store, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    src = next(DEMO.glob("s1_alex_wrist_near_03.csv"))
    lines = src.read_bytes().splitlines(keepends=True)
    f = folder / "take.csv"
    f.write_bytes(b"".join(lines[: len(lines) * 2 // 3]))
    clock = Clock()
    w = FolderWatcher(folder, settle_s=0.1, clock=clock)
    (p,) = settled(w, clock)
    first = import_watched(store, p, ALEX, entry=w.entry(p), clock=clock)
    assert first.status in ("ok", "excluded")
    w.handled(p, w.entry(p).sig, first)
    f.write_bytes(src.read_bytes())  # the exporter went on writing
    (p,) = settled(w, clock)
    second = import_watched(store, p, ALEX, entry=w.entry(p), clock=clock)
    assert second.replaced == first.shot_id and "replaces shot" in second.message
    assert [s.id for s in list_shots(store)] == [second.shot_id]
    assert list_audit(store)[0].action == "shot.replace"
    # a different capture written under the same name is a new shot: nothing is lost
    w.handled(p, w.entry(p).sig, second)
    shutil.copy(next(DEMO.glob("s1_alex_wrist_near_06.csv")), f)
    (p,) = settled(w, clock)
    third = import_watched(store, p, ALEX, entry=w.entry(p), clock=clock)
    assert third.replaced is None and "changed after it was imported" in third.message
    assert len(list_shots(store)) == 2


def _run_loop(store, folder, box, **kw):
    stop = threading.Event()
    outcomes: list[WatchOutcome] = []
    waits: list[tuple[list[str], str]] = []
    th = threading.Thread(target=watch_loop, args=(store, folder, box, stop, outcomes.append),
                          kwargs={"settle_s": 0.1, "poll_s": 0.02, "on_waiting": lambda n, w: waits.append((n, w)),
                                  **kw})
    th.start()
    return stop, th, outcomes, waits


def wait_for(cond, timeout=20.0):
    ev = threading.Event()
    for _ in range(int(timeout / 0.02)):
        if cond():
            return
        ev.wait(0.02)
    raise AssertionError("condition not met in time")


def test_watch_loop_uses_the_assignment_in_force_when_each_file_arrives(store, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    done = sorted(DEMO.glob("s1_alex_wrist_near_0[1-4]*"))
    shutil.copy(done[0], folder / done[0].name)  # backlog, skipped
    box = AssignmentBox(ALEX)
    stop, th, outcomes, waits = _run_loop(store, folder, box, skip=[folder / done[0].name])
    try:
        shutil.copy(done[1], folder / done[1].name)
        wait_for(lambda: len(outcomes) == 1)
        box.set(Assignment(1, "Sam Okafor", "slap", "far"))
        shutil.copy(done[2], folder / done[2].name)
        wait_for(lambda: len(outcomes) == 2)
        box.set(None)  # incomplete (e.g. the target select cleared): the next file waits
        shutil.copy(done[3], folder / done[3].name)
        wait_for(lambda: waits)
        assert waits[-1] == ([done[3].name], "the assignment is incomplete") and len(outcomes) == 2
        box.set(Assignment(1, "Nobody Here", "slap", "far"))  # invalid (no such player): waits too, saying why
        wait_for(lambda: "Nobody Here" in waits[-1][1])
        box.set(ALEX)
        wait_for(lambda: len(outcomes) == 3)
    finally:
        stop.set()
        th.join(10)
    assert not th.is_alive()
    shots = {s.original_name: s for s in list_shots(store)}
    assert done[0].name not in shots  # skipped backlog
    assert (shots[done[1].name].player, shots[done[1].name].target) == ("Alex Tremblay", "near")
    assert (shots[done[2].name].player, shots[done[2].name].shot_type, shots[done[2].name].target) == (
        "Sam Okafor", "slap", "far")
    assert shots[done[3].name].player == "Alex Tremblay"
    assert [o.assignment.player for o in outcomes] == ["Alex Tremblay", "Sam Okafor", "Alex Tremblay"]


def test_watch_loop_imports_the_backlog_and_passes_over_imported_files_quietly(store, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    a, b = sorted(DEMO.glob("s1_alex_wrist_near_0[12]*"))
    shutil.copy(a, folder / a.name)
    import_watched(store, folder / a.name, ALEX)  # imported before watching: not news
    shutil.copy(b, folder / b.name)  # not imported: the backlog
    stop, th, outcomes, _ = _run_loop(store, folder, AssignmentBox(ALEX))
    try:
        wait_for(lambda: len(outcomes) == 1)
        shutil.copy(a, folder / "again.c3d")  # a copy of an imported capture arriving now: reported
        wait_for(lambda: len(outcomes) == 2)
    finally:
        stop.set()
        th.join(10)
    assert [(Path(o.file).name, o.status) for o in outcomes] == [(b.name, "ok"), ("again.c3d", "duplicate")]
