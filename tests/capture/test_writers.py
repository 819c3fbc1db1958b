"""Writers round-trip through the readers: values, gaps, rate, first frame, labels, units."""

from __future__ import annotations

import csv

import ezc3d
import numpy as np
import pytest

from puckapp.capture.c3d import write_c3d
from puckapp.capture.io import detect_format, read_capture, write_capture
from puckapp.capture.qtm import write_qtm_tsv
from puckapp.capture.types import Capture
from puckapp.capture.vicon import write_vicon_csv
from puckapp.errors import PuckappError


def synthetic(n: int = 120, labels=("puck:top", "puck:edge1", "edge2", "ref"), rate: float = 240.0, first: int = 17):
    """A capture with a moving marker and gaps at the start, the middle, the end and a whole frame."""
    rng = np.random.default_rng(42)
    t = np.arange(n) / rate
    xyz = rng.uniform(-3.0, 12.0, size=(n, len(labels), 3))
    xyz[:, 0] = np.stack([0.1 + 20 * t, 2.0 + 0.5 * t, 0.03 - 4.9 * t**2], axis=1)
    m = len(labels)
    xyz[0, 1 % m] = np.nan
    xyz[n // 3 : n // 3 + 7, 2 % m] = np.nan
    xyz[-1, m - 1] = np.nan
    xyz[n // 2, :] = np.nan
    return Capture("", "vicon-csv", rate, first, tuple(labels), xyz)


# (format, extension, units, absolute tolerance in metres): C3D stores float32.
CASES = [
    ("vicon-csv", "csv", "mm", 1e-8),
    ("vicon-csv", "csv", "m", 1e-8),
    ("c3d", "c3d", "mm", 2e-6),
    ("c3d", "c3d", "m", 2e-6),
    ("qtm-tsv", "tsv", "mm", 1e-9),
]


@pytest.mark.parametrize("fmt, ext, units, atol", CASES)
def test_round_trip(tmp_path, fmt, ext, units, atol):
    cap = synthetic()
    path = tmp_path / f"shot.{ext}"
    write_capture(cap, path, fmt, units=units)
    back = read_capture(path)
    assert back.format == fmt and back.path == str(path)
    assert back.rate_hz == cap.rate_hz and back.first_frame == cap.first_frame
    assert back.labels == cap.labels
    np.testing.assert_array_equal(np.isnan(back.xyz), np.isnan(cap.xyz))
    np.testing.assert_allclose(back.xyz, cap.xyz, rtol=0, atol=atol, equal_nan=True)
    # Content, not the extension, identifies what was written.
    renamed = path.rename(tmp_path / "shot.dat")
    assert detect_format(renamed) == fmt


def test_vicon_file_encodes_units_and_gaps_as_nexus_does(tmp_path):
    cap = synthetic(n=5, labels=("puck:a", "b"), first=1)
    path = tmp_path / "m.csv"
    write_vicon_csv(cap, path, units="m")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "Trajectories" and float(rows[1][0]) == cap.rate_hz
    assert rows[2][2] == "puck:a" and rows[2][5] == "b"  # subject prefix only where the label has one
    assert rows[3][:5] == ["Frame", "Sub Frame", "X", "Y", "Z"]
    assert rows[4][2:] == ["m"] * 6
    assert rows[5][5:8] == ["", "", ""] and all(rows[5][2:5])  # marker b missing at frame 1, a present
    assert rows[7][2:8] == [""] * 6  # the all-missing frame n // 2
    assert [int(r[0]) for r in rows[5:10]] == [1, 2, 3, 4, 5]
    assert all(len(r) == 8 for r in rows[5:10])


def test_c3d_file_marks_gaps_with_negative_residual(tmp_path):
    cap = synthetic(n=50)
    path = tmp_path / "shot.c3d"
    write_c3d(cap, path, units="m")
    raw = ezc3d.c3d(str(path))
    assert list(raw["parameters"]["POINT"]["UNITS"]["value"]) == ["m"]
    assert raw["parameters"]["POINT"]["RATE"]["value"][0] == cap.rate_hz
    residuals = raw["data"]["meta_points"]["residuals"][0].T  # (frames, markers)
    np.testing.assert_array_equal(residuals < 0, np.isnan(cap.xyz).any(axis=2))


def test_c3d_with_more_than_255_markers_keeps_every_label(tmp_path):
    labels = tuple(f"subj:m{i:03d}" for i in range(300))
    cap = Capture("", "c3d", 100.0, 0, labels, np.random.default_rng(1).normal(size=(4, 300, 3)))
    path = tmp_path / "many.c3d"
    write_capture(cap, path, "c3d")
    back = read_capture(path)
    assert back.labels == labels
    np.testing.assert_allclose(back.xyz, cap.xyz, atol=1e-6)


def test_qtm_file_writes_gaps_as_zero_triples(tmp_path):
    cap = synthetic(n=3, labels=("a", "b"), first=1)
    path = tmp_path / "q.tsv"
    write_qtm_tsv(cap, path)
    lines = path.read_text().splitlines()
    header = dict(line.split("\t", 1) for line in lines if line.split("\t")[0].isupper())
    assert header["NO_OF_FRAMES"] == "3" and header["NO_OF_MARKERS"] == "2"
    assert header["MARKER_NAMES"] == "a\tb" and float(header["FREQUENCY"]) == cap.rate_hz
    data = [line.split("\t") for line in lines[-3:]]
    assert [float(v) for v in data[0][5:8]] == [0.0, 0.0, 0.0]  # marker b missing at frame 1
    assert [int(d[0]) for d in data] == [1, 2, 3]


def test_bad_writer_arguments(tmp_path):
    cap = synthetic(n=3)
    with pytest.raises(PuckappError, match="unknown capture format 'trc'"):
        write_capture(cap, tmp_path / "x.trc", "trc")
    with pytest.raises(PuckappError, match="unit 'cm'"):
        write_capture(cap, tmp_path / "x.csv", "vicon-csv", units="cm")
    with pytest.raises(PuckappError, match="unit 'in'"):
        write_capture(cap, tmp_path / "x.c3d", "c3d", units="in")
    with pytest.raises(PuckappError, match="always in mm"):
        write_capture(cap, tmp_path / "x.tsv", "qtm-tsv", units="m")
    comma = Capture("", "c3d", 100.0, 0, ("a,b",), np.zeros((1, 1, 3)))
    with pytest.raises(PuckappError, match="cannot be written"):
        write_vicon_csv(comma, tmp_path / "c.csv")
    with pytest.raises(PuckappError, match="cannot write"):
        write_vicon_csv(cap, tmp_path / "no_such_dir" / "x.csv")
