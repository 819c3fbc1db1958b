"""FolderWatcher (no textual) and the terminal drawings (canvas, target face, sketch)."""

from __future__ import annotations

import threading
import time

import pytest

from puckapp.errors import PuckappError
from puckapp.store.watch import FolderWatcher, watch_folder
from puckapp.tui.components.canvas import BRAILLE_BASE, Canvas, View


def test_watcher_ignores_existing_files_and_waits_for_a_stable_size(tmp_path):
    (tmp_path / "old.c3d").write_bytes(b"x" * 10)
    w = FolderWatcher(tmp_path)
    assert w.poll() == []
    f = tmp_path / "new.csv"
    f.write_bytes(b"a" * 5)
    assert w.poll() == []  # first sight: not yet known to be complete
    with open(f, "ab") as fh:
        fh.write(b"b" * 5)  # still growing
    assert w.poll() == []
    assert w.poll() == [f]  # same size twice: ready
    assert w.poll() == []  # reported once only
    (tmp_path / "notes.txt").write_text("not a capture")
    (tmp_path / ".hidden.csv").write_text("temp file of an exporter")
    assert w.poll() == [] and w.poll() == []


def test_watcher_on_a_missing_folder_is_a_puckapp_error(tmp_path):
    with pytest.raises(PuckappError, match="not a folder"):
        FolderWatcher(tmp_path / "missing")


def test_watch_folder_calls_handle_and_survives_a_failing_file(tmp_path):
    stop = threading.Event()
    seen, errors = [], []

    def handle(path):
        seen.append(path.name)
        if path.name.startswith("bad"):
            raise ValueError("boom")

    th = threading.Thread(target=watch_folder, args=(tmp_path, handle, stop),
                          kwargs={"poll_s": 0.02, "on_error": errors.append})
    th.start()
    try:
        time.sleep(0.05)
        (tmp_path / "bad.csv").write_text("1")
        (tmp_path / "good.tsv").write_text("2")
        deadline = time.monotonic() + 30  # a wait, not a speed claim: it ends as soon as both are seen
        while len(seen) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        stop.set()
        th.join(2)
    assert not th.is_alive()
    assert sorted(seen) == ["bad.csv", "good.tsv"]
    assert [str(e) for e in errors] == ["boom"]


def test_canvas_line_circle_and_text():
    c = Canvas(10, 5, View(0, 10, 0, 10))
    c.line(0, 5, 10, 5)
    row = c.lines()[2]  # y = 5 is the middle row of five
    assert all(BRAILLE_BASE < ord(ch) <= BRAILLE_BASE + 0xFF for ch in row)
    c2 = Canvas(20, 10, View.fit(-1, 1, -1, 1, 20, 10, equal=True))
    c2.circle(0, 0, 0.9)
    c2.text(0, 0, "X")
    lines = c2.lines()
    assert lines[5][10] == "X" or lines[4][10] == "X"
    filled = sum(ch != " " for line in lines for ch in line)
    assert 20 < filled < 150  # a ring, not a filled disc or nothing


def test_equal_view_keeps_aspect():
    v = View.fit(0, 183, 0, 122, 80, 20, equal=True, margin=0)
    # dots are square: data units per dot the same on both axes
    assert (v.x1 - v.x0) / (2 * 80) == pytest.approx((v.y1 - v.y0) / (4 * 20))
    assert v.x0 <= 0 and v.x1 >= 183 and v.y0 <= 0 and v.y1 >= 122
