"""Readers on the real pyomeca fixtures (CSV vs C3D of one trial) and on hand-built variants."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

from puckapp.capture.io import detect_format, read_capture
from puckapp.capture.types import Capture
from puckapp.errors import PuckappError

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "pyomeca"
CSV = FIXTURES / "markers.csv"
C3D = FIXTURES / "markers_analogs.c3d"
needs_fixtures = pytest.mark.skipif(not CSV.exists() or not C3D.exists(), reason="pyomeca fixtures missing")


def match_labels(a: tuple[str, ...], b: tuple[str, ...]) -> list[tuple[int, int]]:
    """Pair markers of two captures: exact label first, else the part after the subject prefix
    ("boite:gauche_ext" <-> "gauche_ext") when that bare name is unique on both sides."""
    pairs = []
    bare_b: dict[str, list[int]] = {}
    for j, lab in enumerate(b):
        bare_b.setdefault(lab.rsplit(":", 1)[-1], []).append(j)
    for i, lab in enumerate(a):
        if lab in b:
            pairs.append((i, b.index(lab)))
        else:
            hits = bare_b.get(lab.rsplit(":", 1)[-1], [])
            if len(hits) == 1:
                pairs.append((i, hits[0]))
    return pairs


@needs_fixtures
def test_vicon_fixture_header_and_first_row_match_the_raw_text():
    cap = read_capture(CSV)
    assert cap.format == "vicon-csv"
    assert (cap.rate_hz, cap.n_markers, cap.n_frames, cap.first_frame) == (100.0, 51, 580, 1)
    with open(CSV, newline="") as f:
        rows = list(csv.reader(f))
    raw_labels = [c for c in rows[2] if c]
    assert list(cap.labels) == raw_labels
    assert rows[4][2:5] == ["mm", "mm", "mm"]
    for k, row_index in ((0, 5), (579, 584)):
        row = rows[row_index]
        assert int(row[0]) == cap.first_frame + k
        cells = row[2 : 2 + 3 * 51]
        expected = np.array([float(c) if c else np.nan for c in cells]).reshape(51, 3) / 1000.0
        np.testing.assert_array_equal(np.isnan(cap.xyz[k]), np.isnan(expected))
        np.testing.assert_allclose(cap.xyz[k], expected, rtol=1e-12, equal_nan=True)


@needs_fixtures
def test_csv_and_c3d_fixtures_hold_the_same_trial():
    """Same rate, same markers, same gaps, positions within 0.01 mm; CSV frame 1 is C3D frame 0."""
    v = read_capture(CSV)
    c = read_capture(C3D)
    assert c.format == "c3d"
    assert v.rate_hz == c.rate_hz == 100.0
    assert v.first_frame == c.first_frame + 1
    assert v.n_frames == c.n_frames
    pairs = match_labels(v.labels, c.labels)
    assert len(pairs) == v.n_markers == c.n_markers  # every marker matched (here labels are identical)
    iv, ic = map(list, zip(*pairs))
    a, b = v.xyz[:, iv], c.xyz[:, ic]
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    both = ~np.isnan(a)
    assert np.max(np.abs(a[both] - b[both])) < 1e-5  # 0.01 mm

    box = [k for k, i in enumerate(iv) if v.labels[i].startswith("boite:")]
    assert len(box) == 8
    box_gaps = np.isnan(a[:, box]).any(axis=2)
    gap_lengths = box_gaps.sum(axis=0)
    assert (gap_lengths > 0).sum() == 4 and gap_lengths.max() <= 10 and gap_lengths[gap_lengths > 0].min() >= 3
    np.testing.assert_array_equal(box_gaps, np.isnan(b[:, box]).any(axis=2))
    # The box really moves (~450 mm), so agreement is not agreement of constants.
    centre = np.nanmean(a[:, box], axis=1)
    assert np.max(np.linalg.norm(centre - centre[0], axis=1)) > 0.3


@needs_fixtures
def test_detection_uses_content_not_extension(tmp_path):
    assert detect_format(CSV) == "vicon-csv"
    assert detect_format(C3D) == "c3d"
    fake_c3d = tmp_path / "really_a_csv.c3d"
    fake_csv = tmp_path / "really_a_c3d.csv"
    shutil.copy(CSV, fake_c3d)
    shutil.copy(C3D, fake_csv)
    assert detect_format(fake_c3d) == "vicon-csv"
    assert detect_format(fake_csv) == "c3d"
    assert read_capture(fake_csv).n_frames == 580
    # --format overrides detection: forcing the wrong reader fails with a message, not a crash.
    with pytest.raises(PuckappError, match="not a C3D file"):
        read_capture(fake_c3d, fmt="c3d")


VICON_MULTI = (
    "\r\n,,,\r\n"
    "Devices,,,,,\r\n1000,,,,,\r\n,,Force plate,,,\r\nFrame,Sub Frame,Fx,Fy,Fz\r\n,,N,N,N\r\n"
    "1,0,1,2,3\r\n1,1,1,2,3\r\n\r\n"
    "Trajectories,,,,,,,,,,,\r\n"
    "240,,,,,,,,,,,\r\n"
    ",,puck:top,,,puck:edge,,,ref,,,\r\n"
    "Frame,Sub Frame,X,Y,Z,X,Y,Z,X,Y,Z\r\n"
    ",,m,m,m,m,m,m,m,m,m\r\n"
    "7,0,0.1,0.2,0.3,1.5,-2.5,3.25,,,\r\n"
    "8,0,0.11,0.21,0.31,,,,9,8,7\r\n"
    "9,0,0.12,0.22,0.32,1.6,-2.6,3.35,9,8,7,,,\r\n"
    ",,,,,,,,,,,\r\n"
    "Model Outputs,,,,\r\n100,,,,\r\n,,x,,\r\n"
)


def test_vicon_section_among_others_with_padding_crlf_metres_and_gaps(tmp_path):
    path = tmp_path / "multi.csv"
    path.write_bytes(VICON_MULTI.encode())
    cap = read_capture(path)
    assert cap.format == "vicon-csv" and cap.rate_hz == 240.0 and cap.first_frame == 7
    assert cap.labels == ("puck:top", "puck:edge", "ref")
    expected = np.array(
        [
            [[0.1, 0.2, 0.3], [1.5, -2.5, 3.25], [np.nan] * 3],
            [[0.11, 0.21, 0.31], [np.nan] * 3, [9, 8, 7]],
            [[0.12, 0.22, 0.32], [1.6, -2.6, 3.35], [9, 8, 7]],
        ]
    )
    np.testing.assert_array_equal(cap.xyz, expected)


def test_vicon_with_bom_leading_blank_lines_and_latin1_label(tmp_path):
    text = "\n\nTrajectories\n100\n,,joueur:rondelle_\xe9,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n3,0,1,2,3\n"
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode("latin-1"))
    cap = read_capture(path)
    assert cap.labels == ("joueur:rondelle_\xe9",) and cap.first_frame == 3
    np.testing.assert_allclose(cap.xyz, [[[1e-3, 2e-3, 3e-3]]])


def test_vicon_section_ended_by_next_title_without_blank_line(tmp_path):
    text = "Trajectories\n50\n,,a,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n1,0,1,2,3\n2,0,4,5,6\nModel Outputs\n50\n"
    path = tmp_path / "t.csv"
    path.write_text(text)
    cap = read_capture(path, fmt="vicon-csv")
    np.testing.assert_allclose(cap.xyz[:, 0], [[1e-3, 2e-3, 3e-3], [4e-3, 5e-3, 6e-3]])


def _qtm(lines: list[str]) -> str:
    return "\n".join(lines) + "\n"


QTM_HEAD = [
    "NO_OF_FRAMES\t3",
    "NO_OF_CAMERAS\t8",
    "NO_OF_MARKERS\t2",
    "FREQUENCY\t240",
    "NO_OF_ANALOG\t0",
    "ANALOG_FREQUENCY\t0",
    "DESCRIPTION\t--",
    "TIME_STAMP\t2022-06-03, 10:47:36.627\t94247.45402301",
    "TIME_STAMP\t2022-11-22, 22:00:35",
    "DATA_INCLUDED\t3D",
    "MARKER_NAMES\tpuck_a\tpuck_b\t",
    "TRAJECTORY_TYPES\tMeasured\tMeasured",
]
QTM_EXPECTED = np.array(
    [
        [[786.729, -34.016, 1064.381], [np.nan] * 3],
        [[787.0, -35.0, 1065.0], [10.0, 20.0, 30.0]],
        [[np.nan] * 3, [11.0, 21.0, 31.0]],
    ]
) / 1000.0


@pytest.mark.parametrize(
    "body, first_frame",
    [
        (  # QTM 2019+: column header row, Frame and Time columns, gaps as zero triples
            [
                "Frame\tTime\tpuck_a X\tpuck_a Y\tpuck_a Z\tpuck_b X\tpuck_b Y\tpuck_b Z",
                "5\t0.00000\t786.729\t-34.016\t1064.381\t0.000\t0.000\t0.000",
                "6\t0.00417\t787\t-35\t1065\t10\t20\t30",
                "7\t0.00833\t0\t0\t0\t11\t21\t31 ",
            ],
            5,
        ),
        (  # older QTM: no column header, no Frame/Time, gaps as empty cells
            [
                "786.729\t-34.016\t1064.381\t\t\t",
                "787\t-35\t1065\t10\t20\t30",
                "\t\t\t11\t21\t31",
            ],
            1,
        ),
        (  # no column header but Frame and Time columns, trailing tabs
            [
                "1\t0.0\t786.729\t-34.016\t1064.381\t0\t0\t0\t",
                "2\t0.1\t787\t-35\t1065\t10\t20\t30\t",
                "3\t0.2\t0\t0\t0\t11\t21\t31\t",
            ],
            1,
        ),
    ],
)
def test_qtm_layouts(tmp_path, body, first_frame):
    path = tmp_path / "shot.tsv"
    path.write_text(_qtm(QTM_HEAD + body))
    assert detect_format(path) == "qtm-tsv"
    cap = read_capture(path)
    assert cap.format == "qtm-tsv" and cap.rate_hz == 240.0 and cap.first_frame == first_frame
    assert cap.labels == ("puck_a", "puck_b")
    np.testing.assert_allclose(cap.xyz, QTM_EXPECTED, rtol=1e-12, equal_nan=True)
    np.testing.assert_array_equal(np.isnan(cap.xyz), np.isnan(QTM_EXPECTED))


def test_qtm_column_header_in_another_order_is_followed(tmp_path):
    body = [
        "Frame\tTime\tpuck_b X\tpuck_b Y\tpuck_b Z\tpuck_a X\tpuck_a Y\tpuck_a Z",
        "1\t0\t0\t0\t0\t786.729\t-34.016\t1064.381",
        "2\t0\t10\t20\t30\t787\t-35\t1065",
        "3\t0\t11\t21\t31\t0\t0\t0",
    ]
    path = tmp_path / "swapped.tsv"
    path.write_text(_qtm(QTM_HEAD + body))
    np.testing.assert_allclose(read_capture(path).xyz, QTM_EXPECTED, equal_nan=True)


def test_capture_helpers():
    xyz = np.arange(4 * 3 * 3, dtype=float).reshape(4, 3, 3)
    cap = Capture("", "c3d", 200.0, 10, ("puck:a", "b", "stick:a"), xyz)
    np.testing.assert_array_equal(cap.marker("b"), xyz[:, 1])
    np.testing.assert_array_equal(cap.marker("stick:a"), xyz[:, 2])
    np.testing.assert_array_equal(cap.marker("puck:b"), xyz[:, 1])  # subject prefix not in the file
    with pytest.raises(PuckappError, match="ambiguous"):
        cap.marker("a")
    with pytest.raises(PuckappError, match="no marker 'zz'"):
        cap.marker("zz")
    np.testing.assert_allclose(cap.times, [0, 0.005, 0.010, 0.015])
    np.testing.assert_array_equal(cap.frames, [10, 11, 12, 13])
    assert cap.duration_s == pytest.approx(0.015)
    with pytest.raises(ValueError):
        cap.xyz[0, 0, 0] = 1.0  # frozen value: data are read-only
    xyz[0, 0, 0] = -1.0  # ... and a view of the caller's array, not a copy
    with pytest.raises(ValueError, match="duplicated"):
        Capture("", "c3d", 200.0, 0, ("a", "a"), np.zeros((1, 2, 3)))
    with pytest.raises(ValueError, match="rate_hz"):
        Capture("", "c3d", 0.0, 0, ("a",), np.zeros((1, 1, 3)))
    with pytest.raises(ValueError, match="shape"):
        Capture("", "c3d", 100.0, 0, ("a",), np.zeros((1, 3)))


def test_small_capture_reads_back_in_every_format_with_one_c3d_worker(tmp_path):
    """240 Hz, 1 s, 4 markers in each format: the values come back; C3D files of a batch share one
    reader process (its start is paid once). Read times are `puckapp bench` figures (capture_read_*)."""
    from puckapp.capture import isolate
    from puckapp.capture.io import write_capture

    rng = np.random.default_rng(3)
    cap = Capture("", "c3d", 240.0, 1, ("p1", "p2", "p3", "p4"), rng.normal(size=(240, 4, 3)))
    for fmt, ext in (("vicon-csv", "csv"), ("c3d", "c3d"), ("qtm-tsv", "tsv")):
        path = tmp_path / f"shot.{ext}"
        write_capture(cap, path, fmt)
        got = read_capture(path)
        np.testing.assert_allclose(got.xyz, cap.xyz, atol=2e-6 if fmt == "c3d" else 1e-9)
    read_capture(tmp_path / "shot.c3d")
    starts = isolate.worker().starts
    for _ in range(5):
        read_capture(tmp_path / "shot.c3d")
    assert isolate.worker().starts == starts


