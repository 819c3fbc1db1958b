"""Bad capture files: each must raise PuckappError naming the file and the problem (never a crash)."""

from __future__ import annotations

import os
import struct
import tracemalloc
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from puckapp.capture import textio
from puckapp.capture.io import detect_format, read_capture
from puckapp.errors import PuckappError

C3D_FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "pyomeca" / "markers_analogs.c3d"

GOOD_VICON = "Trajectories\n100\n,,s:a,,,s:b,,\nFrame,Sub Frame,X,Y,Z,X,Y,Z\n,,mm,mm,mm,mm,mm,mm\n"
ROWS = "1,0,1,2,3,4,5,6\n2,0,1,2,3,,,\n3,0,1,2,3,4,5,6\n"
QTM_HEAD = "NO_OF_FRAMES\t2\nNO_OF_MARKERS\t1\nFREQUENCY\t240\nDATA_INCLUDED\t3D\nMARKER_NAMES\tp\n"


def expect_error(path: Path, pattern: str, fmt: str = "auto", **kw) -> str:
    with pytest.raises(PuckappError) as info:
        read_capture(path, fmt, **kw)
    message = str(info.value)
    assert str(path) in message, message
    assert pattern.lower() in message.lower(), message
    assert "\n" not in message
    return message


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_good_base_files_do_read(tmp_path):
    """Guard: the variants below fail because of their one defect, not the base text."""
    assert read_capture(write(tmp_path, "ok.csv", GOOD_VICON + ROWS)).n_frames == 3
    assert read_capture(write(tmp_path, "ok.tsv", QTM_HEAD + "1\t2\t3\n4\t5\t6\n")).n_frames == 2


@pytest.mark.parametrize("fmt", ["auto", "vicon-csv", "c3d", "qtm-tsv"])
def test_missing_empty_and_directory(tmp_path, fmt):
    expect_error(tmp_path / "nope.csv", "no such file", fmt)
    expect_error(write(tmp_path, "empty.c3d", ""), "file is empty", fmt)
    expect_error(tmp_path, "is a directory", fmt)


def test_unknown_format_name_and_unrecognised_content(tmp_path):
    path = write(tmp_path, "ok.csv", GOOD_VICON + ROWS)
    expect_error(path, "unknown capture format 'trc'", "trc")
    expect_error(write(tmp_path, "notes.dat", "hello\nworld\n"), "cannot tell the capture format")


@pytest.mark.parametrize(
    "name, text, pattern",
    [
        ("short_row", GOOD_VICON + "1,0,1,2,3,4,5,6\n2,0,1,2,3\n", "line 7 has 5 columns, expected 8"),
        ("non_numeric", GOOD_VICON + "1,0,1,2,3,4,5,6\n2,0,1,abc,3,4,5,6\n",
         "line 7, column 4: non-numeric cell 'abc'"),
        ("letter_row", GOOD_VICON + "1,0,1,2,3,4,5,6\nx,0,1,2,3,4,5,6\n", "line 7: non-numeric cell 'x'"),
        ("infinite", GOOD_VICON + "1,0,1,2,inf,4,5,6\n", "infinite"),
        ("extra_value", GOOD_VICON + "1,0,1,2,3,4,5,6,7\n", "beyond the 8 columns"),
        ("no_section", "Devices\n1000\n,,fp,,\nFrame,Sub Frame,Fx,Fy,Fz\n,,N,N,N\n1,0,1,2,3\n",
         "no 'Trajectories' section"),
        ("duplicate", GOOD_VICON.replace("s:b", "s:a") + ROWS, "duplicated marker labels 's:a'"),
        ("rate_zero", GOOD_VICON.replace("\n100\n", "\n0\n") + ROWS, "rate must be positive"),
        ("rate_missing", GOOD_VICON.replace("\n100\n", "\n,,,\n") + ROWS, "rate is missing"),
        ("rate_text", GOOD_VICON.replace("\n100\n", "\nfast\n") + ROWS, "'fast' is not a number"),
        ("units_cm", GOOD_VICON.replace(",,mm,mm,mm,", ",,cm,cm,cm,") + ROWS, "unit 'cm' is not supported"),
        ("no_rows", GOOD_VICON + "\n", "no data rows"),
        ("header_cut", "Trajectories\n100\n,,s:a,,\n", "ends before its header rows"),
        ("frame_jump", GOOD_VICON + "1,0,1,2,3,4,5,6\n3,0,1,2,3,4,5,6\n", "frame numbers jump from 1 to 3"),
        ("bad_axis", GOOD_VICON.replace("X,Y,Z,X,Y,Z", "X,Y,Z,X,Z,Y") + ROWS, "expected 'Y'"),
        ("label_missing", GOOD_VICON.replace(",,s:a,,,s:b,,", ",,s:a,,,,,") + ROWS, "marker 2 has an empty label"),
    ],
)
def test_bad_vicon(tmp_path, name, text, pattern):
    path = write(tmp_path, f"{name}.csv", text)
    expect_error(path, pattern)


@pytest.mark.parametrize(
    "name, text, pattern",
    [
        ("short_row", QTM_HEAD + "1\t2\t3\n4\t5\n", "line 7 has 2 columns, expected 3"),
        ("non_numeric", QTM_HEAD + "1\t2\t3\n4\tfive\t6\n", "non-numeric cell 'five'"),
        ("duplicate", QTM_HEAD.replace("NO_OF_MARKERS\t1", "NO_OF_MARKERS\t2").replace("\tp\n", "\tp\tp\n")
         + "1\t2\t3\t4\t5\t6\n1\t2\t3\t4\t5\t6\n", "duplicated marker labels 'p'"),
        ("rate_zero", QTM_HEAD.replace("FREQUENCY\t240", "FREQUENCY\t0") + "1\t2\t3\n4\t5\t6\n",
         "rate must be positive"),
        ("rate_missing", QTM_HEAD.replace("FREQUENCY\t240\n", "") + "1\t2\t3\n4\t5\t6\n", "rate is missing"),
        ("frames_mismatch", QTM_HEAD + "1\t2\t3\n", "NO_OF_FRAMES is 2 but the file holds 1"),
        ("marker_count", QTM_HEAD.replace("NO_OF_MARKERS\t1", "NO_OF_MARKERS\t3") + "1\t2\t3\n4\t5\t6\n",
         "NO_OF_MARKERS is 3"),
        ("no_names", QTM_HEAD.replace("MARKER_NAMES\tp\n", "") + "1\t2\t3\n4\t5\t6\n", "no MARKER_NAMES"),
        ("six_dof", QTM_HEAD.replace("\t3D", "\t6D") + "1\t2\t3\n4\t5\t6\n", "DATA_INCLUDED is '6D'"),
        ("after_blank", QTM_HEAD + "1\t2\t3\n\n4\t5\t6\n", "data continues after a blank line"),
        ("header_col", QTM_HEAD + "Frame\tTime\tq X\tq Y\tq Z\n1\t0\t1\t2\t3\n2\t0\t4\t5\t6\n", "no 'p X' column"),
    ],
)
def test_bad_qtm(tmp_path, name, text, pattern):
    path = write(tmp_path, f"{name}.tsv", text)
    expect_error(path, pattern)


def _c3d_with(tmp_path: Path, name: str, labels=("a", "b"), units="mm") -> Path:
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [units]
    c3d["data"]["points"] = np.ones((4, len(labels), 5))
    path = tmp_path / name
    c3d.write(str(path))
    return path


def _zero_rate(path: Path) -> Path:
    """Patch every stored 100 Hz rate (header word 11-12, POINT:RATE) to 0: ezc3d aborts the
    process if asked to write rate 0, so such a file can only be made by editing bytes."""
    raw = bytearray(path.read_bytes())
    hundred = struct.pack("<f", 100.0)
    assert raw[20:24] == hundred
    raw[20:24] = bytes(4)
    at = raw.find(b"RATE")
    while at >= 0:
        value = raw.find(hundred, at, at + 12)
        if value >= 0:
            raw[value : value + 4] = bytes(4)
        at = raw.find(b"RATE", at + 1)
    path.write_bytes(bytes(raw))
    return path


def test_c3d_bad_parameters(tmp_path):
    assert read_capture(_c3d_with(tmp_path, "ok.c3d")).n_frames == 5  # guard
    expect_error(_c3d_with(tmp_path, "dup.c3d", labels=("a", "a")), "duplicated marker labels 'a'")
    expect_error(_zero_rate(_c3d_with(tmp_path, "rate.c3d")), "rate must be positive")
    expect_error(_c3d_with(tmp_path, "units.c3d", units="in"), "POINT:UNITS 'in' is not supported")


def test_c3d_that_ezc3d_cannot_parse(tmp_path):
    rng = np.random.default_rng(7)
    noise = tmp_path / "noise.c3d"
    noise.write_bytes(rng.integers(0, 256, 5000, dtype=np.uint8).tobytes())
    expect_error(noise, "c3d")  # auto: extension hint, then the C3D reader says what is wrong
    expect_error(noise, "not a C3D file", "c3d")
    keyed = bytearray(rng.integers(0, 256, 5000, dtype=np.uint8).tobytes())
    keyed[0], keyed[1] = 2, 0x50  # passes the signature check; the parameter section check refuses it
    fake = tmp_path / "keyed.c3d"
    fake.write_bytes(bytes(keyed))
    assert detect_format(fake) == "c3d"
    expect_error(fake, "C3D parameter section has processor type")


@pytest.mark.skipif(not C3D_FIXTURE.exists(), reason="pyomeca fixture missing")
@pytest.mark.parametrize("keep", [300, 5000])
def test_truncated_real_c3d(tmp_path, keep):
    raw = C3D_FIXTURE.read_bytes()
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(raw[:keep])
    message = expect_error(cut, "c3d")
    assert any(word in message for word in ("truncated", "cannot parse", "not a C3D file")), message


@pytest.mark.skipif(not C3D_FIXTURE.exists(), reason="pyomeca fixture missing")
@pytest.mark.parametrize("keep", [600_000, -100])
def test_a_c3d_cut_inside_its_data_keeps_its_whole_frames_as_ezc3d_does(tmp_path, keep):
    """ezc3d stops at the end of the file and keeps the frames it read (issue 22): puckapp agrees, and says so."""
    raw = C3D_FIXTURE.read_bytes()
    full = read_capture(C3D_FIXTURE)
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(raw[:keep])
    capture = read_capture(cut)
    assert 0 < capture.n_frames < full.n_frames
    np.testing.assert_array_equal(capture.xyz, full.xyz[:capture.n_frames])
    assert any("cut short" in note for note in capture.notes)


def test_million_row_vicon_is_read_with_bounded_memory_or_refused(tmp_path, monkeypatch):
    n = 1_000_000
    path = tmp_path / "long.csv"
    with open(path, "w") as f:
        f.write("Trajectories\n1000\n,,a,,,b,,\nFrame,Sub Frame,X,Y,Z,X,Y,Z\n,,mm,mm,mm,mm,mm,mm\n")
        f.write("".join(f"{i},0,1.5,-2.5,{i % 997},4,,6\n" if i % 10 == 0 else f"{i},0,1.5,-2.5,{i % 997},4,5,6\n"
                        for i in range(1, n + 1)))
    sources = []

    class Spy(textio.TextSource):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            sources.append(self)

    monkeypatch.setattr(textio, "TextSource", Spy)
    with pytest.raises(PuckappError, match="more than 1000 frames"):
        read_capture(path, max_frames=1000)
    size = path.stat().st_size
    # The refusal comes at the first block of rows, long before the whole file is read.
    assert sources[-1].bytes_read <= 3 * textio.CHUNK_BYTES and sources[-1].bytes_read < size / 2

    tracemalloc.start()
    cap = read_capture(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert sources[-1].bytes_read == size
    assert cap.n_frames == n and cap.first_frame == 1 and cap.rate_hz == 1000.0
    np.testing.assert_allclose(cap.xyz[:, 0, 2], (np.arange(1, n + 1) % 997) / 1000.0)
    # Every 10th row has one empty coordinate of b: the whole marker is missing there, and only there.
    assert np.isnan(cap.xyz[9::10, 1]).all() and not np.isnan(np.delete(cap.xyz[:, 1], np.s_[9::10], axis=0)).any()
    result_bytes = cap.xyz.nbytes
    assert peak < 6 * result_bytes, f"peak {peak / 2**20:.0f} MiB for a {result_bytes / 2**20:.0f} MiB result"


def test_file_size_limit(tmp_path):
    path = write(tmp_path, "ok.csv", GOOD_VICON + ROWS)
    expect_error(path, "above the", max_bytes=64)


def test_unreadable_file(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root can read files without permission bits")
    path = write(tmp_path, "locked.csv", GOOD_VICON + ROWS)
    path.chmod(0)
    expect_error(path, "permission denied")
