"""The capture-format registry: detection, reading, writing and the suffix lists all ask it, so a
fourth format is one module (here: a JSON format defined in this test)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from puckapp.capture import formats
from puckapp.capture.io import detect_format, read_capture, write_capture
from puckapp.capture.types import Capture
from puckapp.errors import PuckappError


class JsonFormat:
    """A toy fourth format: {"puckapp-json": 1, "rate_hz": ..., "labels": [...], "xyz": [...]}."""

    name, suffixes, label = "toy-json", (".pjson",), "puckapp toy JSON"

    def sniff(self, head: formats.Head) -> int:
        return formats.CERTAIN if head.data.lstrip().startswith(b'{"puckapp-json"') else formats.NO

    def read(self, path: str, *, max_frames: int, max_bytes: int) -> Capture:
        d = json.loads(Path(path).read_text())
        return Capture(path, self.name, d["rate_hz"], 0, tuple(d["labels"]), np.array(d["xyz"], float))

    def write(self, capture: Capture, path: str, *, units: str = "mm") -> None:
        Path(path).write_text(json.dumps({"puckapp-json": 1, "rate_hz": capture.rate_hz,
                                          "labels": list(capture.labels), "xyz": capture.xyz.tolist()}))


@pytest.fixture
def toy():
    fmt = formats.register(JsonFormat())
    yield fmt
    formats.unregister(fmt.name)


def test_the_shipped_formats_are_registered_with_their_suffixes():
    assert formats.names() == ("vicon-csv", "c3d", "qtm-tsv")
    assert formats.suffixes() == (".csv", ".c3d", ".tsv")
    assert formats.short_names() == {"csv": "vicon-csv", "c3d": "c3d", "tsv": "qtm-tsv"}
    assert all(isinstance(f, formats.CaptureFormat) for f in formats.formats())


def test_a_fourth_format_is_detected_read_written_and_imported_by_folder(toy, tmp_path):
    from puckapp.store.importer import capture_files
    from puckapp.store.watch import _suffixes

    cap = Capture("x", "toy-json", 240.0, 0, ("REF", "puck:a"), np.arange(12.0).reshape(2, 2, 3) / 10)
    path = tmp_path / "shot.data"  # a suffix nobody knows: the content decides
    write_capture(cap, path, "toy-json")
    assert detect_format(path) == "toy-json"
    back = read_capture(path)
    assert back.format == "toy-json" and back.labels == cap.labels and np.allclose(back.xyz, cap.xyz)
    (tmp_path / "folder").mkdir()
    write_capture(cap, tmp_path / "folder" / "a.pjson", "toy-json")
    (tmp_path / "folder" / "notes.txt").write_text("not a capture")
    assert [p.name for p in capture_files([tmp_path / "folder"])] == ["a.pjson"]
    assert ".pjson" in _suffixes() and ".pjson" in formats.suffixes()


def test_unregistered_it_is_gone_and_unknown_names_are_one_line_errors(tmp_path):
    fmt = formats.register(JsonFormat())
    formats.unregister(fmt.name)
    assert "toy-json" not in formats.names()
    with pytest.raises(PuckappError, match=r"unknown capture format 'toy-json' \(choose auto, vicon-csv, c3d, qtm-tsv\)"):
        read_capture(tmp_path / "x.csv", "toy-json")
    with pytest.raises(ValueError, match="already registered"):
        formats.register(type("Dup", (JsonFormat,), {"name": "dup", "suffixes": (".csv",)})())


def test_detection_ranks_signatures_over_first_lines_over_hints(tmp_path):
    vicon_hint = tmp_path / "a.tsv"
    vicon_hint.write_text("something\nTrajectories\n100\n")
    assert detect_format(vicon_hint) == "vicon-csv"  # a hint in the content beats the suffix
    qtm_first = tmp_path / "b.csv"
    qtm_first.write_text("NO_OF_FRAMES\t3\nTrajectories\n")
    assert detect_format(qtm_first) == "qtm-tsv"  # a known first line beats a later hint
    plain = tmp_path / "c.c3d"
    plain.write_text("nothing to see\n")
    assert detect_format(plain) == "c3d"  # content says nothing: the suffix decides
