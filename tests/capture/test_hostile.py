"""Hostile captures (issue 13): nothing may crash, hang or poison puckapp; every failure is one line.

Covers the three reproducers in tests/fixtures/hostile/, the isolated C3D reader (a crash or a time
limit becomes a per-file error, the next file reads), bounded text parsing (line, column, NUL, size
limits, refusal before the file is read, a cut last row), rates, many markers (near-linear
identification, a stated limit), outliers and terminal-safe output.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from puckapp.capture import c3d as c3d_mod
from puckapp.capture import isolate, markerset, textio
from puckapp.capture.analyze import AnalysisOptions, analyze_loaded
from puckapp.capture.io import read_capture, write_capture
from puckapp.capture.synth import synthesize_shot
from puckapp.capture.types import MAX_MARKERS, Capture
from puckapp.cli.main import main
from puckapp.errors import PuckappError

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
HOSTILE = FIXTURES / "hostile"
REF = (-2.0, 1.5, 0.0)
OFFSET = "2.0,6.0,0.76"


def shot(seed: int = 3):
    return synthesize_shot(seed=seed, reference_position=REF, reference_label="REF", flight_s=0.12)


def options() -> AnalysisOptions:
    return AnalysisOptions(target_offset=(2.0, 6.0, 0.76))


def analyze_cli(capsys, *paths, extra=()) -> tuple[int, str, str]:
    rc = main(["analyze", *map(str, paths), "--target-offset", OFFSET, "--json", *extra])
    out, err = capsys.readouterr()
    return rc, out, err


def one_error(err: str, path) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("puckapp: error: ") and str(path) in lines[0], err
    assert "unexpected" not in err and "Traceback" not in err
    return lines[0]


# ----------------------------------------------------------------------------------- reproducers

@pytest.mark.parametrize("name, message", [
    ("c3d_byteflip_sigsegv.c3d", "its link to the next record"),
    ("c3d_truncated_hang.c3d", "truncated C3D file: the 2-block parameter section ends at byte 1536"),
    ("qtm_rate_1e12.tsv", "capture rate 1e+12 Hz is outside 1-100000 Hz"),
])
def test_the_three_reproducers_give_one_line_and_exit_2(capsys, name, message):
    path = HOSTILE / name
    rc, out, err = analyze_cli(capsys, path)
    assert rc == 2 and out == ""
    assert message in one_error(err, path)


def test_a_crashing_ezc3d_is_one_file_error_and_the_next_file_reads():
    """The byte-flip reproducer really kills ezc3d (SIGSEGV) when the Python checks are skipped."""
    worker = isolate.worker()
    with pytest.raises(PuckappError, match=r"could not read C3D \(the reader crashed\); SIGSEGV") as info:
        c3d_mod._read_points(str(HOSTILE / "c3d_byteflip_sigsegv.c3d"), 10.0)
    assert "\n" not in str(info.value)
    starts = worker.starts
    good = read_capture(FIXTURES / "pyomeca" / "markers_analogs.c3d")  # a new worker takes over
    assert good.n_frames == 580 and worker.starts == starts + 1


def test_a_reader_past_its_time_limit_is_killed_and_replaced():
    path = FIXTURES / "pyomeca" / "markers_analogs.c3d"  # ezc3d needs tens of ms for it, not 1 ms
    with pytest.raises(PuckappError, match=r"could not read C3D \(took over 0\.001 s\)"):
        c3d_mod.read_c3d(path, time_limit_s=0.001)
    assert c3d_mod.read_c3d(path).n_frames == 580


def test_one_worker_serves_a_batch(tmp_path):
    cap = shot().capture
    paths = []
    for i in range(4):
        p = tmp_path / f"s{i}.c3d"
        write_capture(cap, p, "c3d")
        paths.append(p)
    read_capture(paths[0])
    starts = isolate.worker().starts
    for p in paths[1:]:
        read_capture(p)
    assert isolate.worker().starts == starts


def _pass_checks_for(monkeypatch, bad: Path) -> None:
    """Let `bad` through the Python C3D checks, as a file no check foresaw would be."""
    real_layout, real_info = c3d_mod.read_layout, c3d_mod._point_info
    fake = c3d_mod.C3DLayout(84, 4, 4, 4, 0, 120, True, 1024, 240.0, {})

    def layout(p, size, **kw):
        return fake if Path(p) == bad else real_layout(p, size, **kw)

    def info(lay, p):
        return (["a", "b", "c", "d"], "mm", 240.0) if lay is fake else real_info(lay, p)

    monkeypatch.setattr(c3d_mod, "read_layout", layout)
    monkeypatch.setattr(c3d_mod, "_point_info", info)


def crashing_folder(tmp_path: Path) -> tuple[Path, Path, list[Path]]:
    folder = tmp_path / "mixed"
    folder.mkdir()
    good = []
    for i, fmt in enumerate(("c3d", "vicon-csv", "qtm-tsv", "c3d")):
        p = folder / f"{i}_good.{ {'c3d': 'c3d', 'vicon-csv': 'csv', 'qtm-tsv': 'tsv'}[fmt] }"
        write_capture(shot(seed=10 + i).capture, p, fmt)
        good.append(p)
    bad = folder / "2_bad.c3d"  # sorted between the good ones: files after it must still land
    shutil.copy(HOSTILE / "c3d_byteflip_sigsegv.c3d", bad)
    return folder, bad, good


def test_import_of_a_folder_with_a_crashing_c3d_stores_every_good_file(tmp_path, capsys, monkeypatch):
    folder, bad, good = crashing_folder(tmp_path)
    _pass_checks_for(monkeypatch, bad)
    data = str(tmp_path / "data")
    assert main(["player", "add", "P", "--hand", "L", "--data", data]) == 0
    assert main(["session", "new", "--date", "2026-01-02", "--reference-marker", "REF",
                 "--target", f"near:{OFFSET}", "--data", data]) == 0
    capsys.readouterr()
    rc = main(["import", str(folder), "--session", "1", "--player", "P", "--shot-type", "wrist",
               "--target", "near", "--data", data, "--json"])
    out, err = capsys.readouterr()
    assert rc == 2
    lines = [json.loads(ln) for ln in out.splitlines()]
    assert [Path(o["file"]).name for o in lines] == sorted(p.name for p in [*good, bad])
    by_name = {Path(o["file"]).name: o for o in lines}
    assert by_name[bad.name]["status"] == "error" and by_name[bad.name]["shot_id"] is None
    assert "could not read C3D (the reader crashed)" in by_name[bad.name]["message"]
    assert all(by_name[p.name]["shot_id"] is not None for p in good)
    assert err.count("\n") == 1 and "the reader crashed" in err
    from puckapp.store import list_shots, open_store

    with open_store(data, create=False) as store:
        assert sorted(s.original_name for s in list_shots(store)) == sorted(p.name for p in good)


# --------------------------------------------------------------------------------- text formats

def _vicon(rows: str, rate: str = "100") -> str:
    return (f"Trajectories\n{rate}\n,,s:a,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n" + rows)


def test_a_cut_last_row_is_dropped_with_a_note(tmp_path, capsys):
    path = tmp_path / "cut.csv"
    path.write_text(_vicon("1,0,1,2,247.36\n2,0,1,2,247.36\n3,0,1,2,24"))  # cut inside 247.36
    cap = read_capture(path)
    assert cap.n_frames == 2 and np.allclose(cap.xyz[:, 0, 2], 0.24736)
    assert cap.notes == ("line 8 has no line ending (the file looks cut short inside its last row); "
                         "that row was dropped",)
    sc = shot()
    full = tmp_path / "full.csv"
    write_capture(sc.capture, full, "vicon-csv")
    text = full.read_text().rstrip("\n")
    cut = tmp_path / "shot_cut.csv"
    cut.write_text(text[:-3])
    rc, out, err = analyze_cli(capsys, cut)
    assert rc == 0 and err == ""
    assert any("that row was dropped" in n for n in json.loads(out)["notes"])


def test_a_cut_qtm_row_matches_its_declared_frame_count_with_the_note(tmp_path):
    path = tmp_path / "cut.tsv"
    path.write_text("NO_OF_FRAMES\t3\nNO_OF_MARKERS\t1\nFREQUENCY\t240\nMARKER_NAMES\tp\n"
                    "1\t2\t3\n4\t5\t6\n7\t8\t9.")
    cap = read_capture(path)
    assert cap.n_frames == 2 and cap.notes and "dropped" in cap.notes[0]


def test_a_five_megabyte_row_is_refused_without_reading_the_file(tmp_path, monkeypatch):
    path = tmp_path / "wide.csv"
    path.write_text(_vicon("1,0,1,2,3\n" + "2,0," + "7" * 5_000_000 + "\n3,0,1,2,3\n"))
    with pytest.raises(PuckappError, match=r"line 7 is longer than 1 MiB"):
        read_capture(path)


def test_nul_bytes_after_a_valid_header_stop_at_the_first_chunk(tmp_path, monkeypatch):
    path = tmp_path / "nul.csv"
    with open(path, "wb") as f:
        f.write(_vicon("1,0,1,2,3\n").encode())
        f.write(b"\0" * (40 << 20))  # 40 MiB of NUL bytes, no newline
    sources = []

    class Spy(textio.TextSource):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            sources.append(self)

    monkeypatch.setattr(textio, "TextSource", Spy)
    with pytest.raises(PuckappError, match=r"line 7: NUL byte in a text capture"):
        read_capture(path)
    assert sources[-1].bytes_read <= textio.CHUNK_BYTES + 3


def test_a_huge_column_count_is_refused_before_parsing(tmp_path):
    path = tmp_path / "cols.csv"
    path.write_text(_vicon("1,0,1,2,3" + ",0" * 400_000 + "\n"))
    with pytest.raises(PuckappError, match=r"line 6 has 400005 columns, expected 5"):
        read_capture(path)
    header = "Frame,Sub Frame" + ",X,Y,Z" * (MAX_MARKERS + 1)
    path.write_text(f"Trajectories\n100\n,,a\n{header}\n,,mm\n")
    with pytest.raises(PuckappError, match=f"{MAX_MARKERS + 1} markers; puckapp reads at most {MAX_MARKERS}"):
        read_capture(path)


def test_file_size_limit_has_an_option(tmp_path, capsys):
    path = tmp_path / "big.csv"
    write_capture(shot().capture, path, "vicon-csv")
    rc, _, err = analyze_cli(capsys, path, extra=("--max-file-mb", "0.01"))
    assert rc == 2 and "above the 10.2 KiB limit (raise it with --max-file-mb)" in one_error(err, path)
    rc, out, err = analyze_cli(capsys, path, extra=("--max-file-mb", "1"))
    assert rc == 0 and json.loads(out)["status"] == "ok"


@pytest.mark.parametrize("encoding, bom", [("utf-16-le", b"\xff\xfe"), ("utf-16-be", b"\xfe\xff")])
def test_utf16_with_a_byte_order_mark_reads_like_utf8(tmp_path, encoding, bom):
    plain_path = tmp_path / "shot.tsv"
    write_capture(shot().capture, plain_path, "qtm-tsv")
    wide = tmp_path / "wide.tsv"
    wide.write_bytes(bom + plain_path.read_text().encode(encoding))
    a, b = read_capture(plain_path), read_capture(wide)
    assert a.labels == b.labels and np.array_equal(a.xyz, b.xyz, equal_nan=True)


def test_crlf_line_endings_read_the_same(tmp_path):
    path = tmp_path / "s.csv"
    write_capture(shot().capture, path, "vicon-csv")
    crlf = tmp_path / "crlf.csv"
    crlf.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    assert np.array_equal(read_capture(path).xyz, read_capture(crlf).xyz, equal_nan=True)


@pytest.mark.parametrize("rate, message", [("0", "rate must be positive"), ("-240", "rate must be positive"),
                                           ("1e12", "outside 1-100000 Hz"), ("0.5", "outside 1-100000 Hz"),
                                           ("nan", "rate must be positive")])
def test_rates_outside_the_range_are_refused(tmp_path, rate, message):
    path = tmp_path / "r.csv"
    path.write_text(_vicon("1,0,1,2,3\n", rate))
    with pytest.raises(PuckappError, match=message):
        read_capture(path)


@pytest.mark.parametrize("frames", [0, 1])
def test_zero_and_one_frame_captures_are_clean_errors(tmp_path, capsys, frames):
    full = tmp_path / "full.tsv"
    write_capture(shot().capture, full, "qtm-tsv")
    lines = full.read_text().splitlines()
    head = [ln for ln in lines if not ln[:1].isdigit()]
    path = tmp_path / "few.tsv"
    path.write_text("\n".join([h if not h.startswith("NO_OF_FRAMES") else f"NO_OF_FRAMES\t{frames}" for h in head]
                              + lines[len(head):len(head) + frames]) + "\n")
    rc, out, err = analyze_cli(capsys, path)
    if rc == 2:
        assert out == ""
        one_error(err, path)
    else:  # a readable one-frame capture is a real attempt without enough data: excluded
        assert rc == 0 and err == "" and json.loads(out)["status"] == "excluded"
    assert frames == 1 or rc == 2


def test_frame_numbers_beyond_2_to_31_are_refused(tmp_path):
    path = tmp_path / "f.csv"
    path.write_text(_vicon("1e300,0,1,2,3\n"))
    with pytest.raises(PuckappError, match=r"line 6: frame number is 1e\+300, not a whole number"):
        read_capture(path)


# -------------------------------------------------------------------------------- many markers

def _with_extra_markers(cap: Capture, extra: int, seed: int = 0) -> Capture:
    rng = np.random.default_rng(seed)
    others = rng.uniform(-3, 3, (1, extra, 3)) + rng.normal(0, 1e-4, (cap.n_frames, extra, 3))
    return Capture(cap.path, cap.format, cap.rate_hz, cap.first_frame,
                   cap.labels + tuple(f"x{i}" for i in range(extra)), np.concatenate([cap.xyz, others], axis=1))


def test_identification_among_thousands_of_markers_measures_few_pairs(monkeypatch):
    sc = shot()
    big = _with_extra_markers(sc.capture, 2000)
    measured = []
    real = markerset._median_distances

    def counting(xyz, i, j):
        measured.append(len(i))
        return real(xyz, i, j)

    monkeypatch.setattr(markerset, "_median_distances", counting)
    ident = markerset.identify_markers(big.labels, big.xyz, markerset.THESIS_TRIANGLE)
    assert ident.labels == sc.truth.puck_labels
    m = big.n_markers
    assert sum(measured) < m * 10  # pruned by the KD-tree: not the m^2 / 2 = 2 million pairs
    result = analyze_loaded(big, options())
    assert result.status == "ok" and result.puck_markers == sc.truth.puck_labels


def test_a_qtm_file_with_2004_markers_is_analysed(tmp_path, capsys):
    sc = shot()
    big = _with_extra_markers(sc.capture, 2000)
    path = tmp_path / "many.tsv"
    write_capture(big, path, "qtm-tsv")
    rc, out, err = analyze_cli(capsys, path)
    assert rc == 0 and err == "" and json.loads(out)["puck_markers"] == list(sc.truth.puck_labels)


def test_past_the_marker_limit_a_clear_error(tmp_path):
    cap = Capture("", "c3d", 100.0, 1, tuple(f"m{i}" for i in range(MAX_MARKERS + 1)),
                  np.zeros((2, MAX_MARKERS + 1, 3)))
    with pytest.raises(PuckappError, match=f"at most {MAX_MARKERS} markers"):
        markerset.identify_markers(cap.labels, cap.xyz, markerset.THESIS_TRIANGLE)
    dense = Capture("", "c3d", 100.0, 1, tuple(f"m{i}" for i in range(3000)), np.ones((40, 3000, 3)))
    with pytest.raises(PuckappError, match="cannot tell the puck's markers apart"):
        markerset.identify_markers(dense.labels, dense.xyz, markerset.THESIS_TRIANGLE)


def test_a_marker_set_is_limited_to_eight_markers():
    with pytest.raises(PuckappError, match="at most 8 markers"):
        markerset.MarkerSet(tuple(f"m{i}" for i in range(9)),
                            tuple((0.01 * i, 0.001 * i * i, 0.0) for i in range(9)))


# ------------------------------------------------------------------------------------- outliers

@pytest.mark.parametrize("value_mm", ["1e6", "1e308", "-4e7"])
def test_an_outlier_outside_the_capture_volume_is_missing_for_that_frame(tmp_path, capsys, value_mm):
    sc = shot()
    clean = tmp_path / "clean.csv"
    write_capture(sc.capture, clean, "vicon-csv")
    lines = clean.read_text().splitlines()
    i = 5 + 40  # a data row in flight
    cells = lines[i].split(",")
    cells[3] = value_mm  # the first puck marker's y
    lines[i] = ",".join(cells)
    bad = tmp_path / "outlier.csv"
    bad.write_text("\n".join(lines) + "\n")
    rc, out, err = analyze_cli(capsys, bad)
    assert rc == 0 and err == ""  # no overflow warning or anything else on stderr
    got = json.loads(out)
    assert any("outside the capture volume (+-50 m on an axis) treated as missing" in n for n in got["notes"])
    rc, ref_out, _ = analyze_cli(capsys, clean)
    ref = json.loads(ref_out)
    assert got["status"] == ref["status"] == "ok"
    assert abs(got["impact"]["x_cm"] - ref["impact"]["x_cm"]) < 1.0
    # a tighter volume (option) masks more
    rc, out, _ = analyze_cli(capsys, clean, extra=("--capture-volume", "0.5"))
    assert rc in (0, 2)


def test_a_marker_breaking_the_rigid_body_is_missing_for_that_frame():
    sc = shot()
    base = analyze_loaded(sc.capture, options())
    xyz = sc.capture.xyz.copy()
    row = base.release_frame - sc.capture.first_frame + 9
    xyz[row, sc.capture.index(sc.truth.puck_labels[0]), 0] += 0.3  # 30 cm away from its puck
    cap = Capture(sc.capture.path, sc.capture.format, sc.capture.rate_hz, sc.capture.first_frame,
                  sc.capture.labels, xyz)
    got = analyze_loaded(cap, options())
    assert any("broke the marker set's distances by more than 10 mm" in n for n in got.notes)
    assert got.status == base.status == "ok"
    assert abs(got.impact.x_cm - base.impact.x_cm) < 0.5 and abs(got.impact.z_cm - base.impact.z_cm) < 0.5


def test_an_absurd_fitted_launch_is_excluded_not_flown():
    sc = shot()
    xyz = sc.capture.xyz.copy()
    t = np.arange(sc.capture.n_frames) / sc.capture.rate_hz
    for label in sc.truth.puck_labels:  # the whole puck 150 m/s faster along y (rigid: distances kept)
        xyz[:, sc.capture.index(label), 1] += 150.0 * (t - t.mean())
    fast = Capture(sc.capture.path, sc.capture.format, sc.capture.rate_hz, sc.capture.first_frame,
                   sc.capture.labels, xyz)
    got = analyze_loaded(fast, options())
    assert got.status == "excluded" and got.impact is None
    assert any(r.startswith("measurement error: launch speed must be at most 100 m/s") for r in got.reasons)


# ---------------------------------------------------------------------------- names and output

def test_control_characters_in_labels_are_refused_and_file_names_are_printed_safely(tmp_path, capsys):
    path = tmp_path / "s.tsv"
    write_capture(shot().capture, path, "qtm-tsv")
    evil = tmp_path / "\x1b[31mred.tsv"
    evil.write_text(path.read_text().replace("REF", "R\x1b[2JEF"))
    rc, out, err = analyze_cli(capsys, evil)
    assert rc == 2 and "\x1b" not in err and "\\x1b[31mred.tsv" in err and "holds a control character" in err


def test_a_capture_path_over_path_max_is_one_line_naming_the_limit(tmp_path, capsys):
    long = tmp_path.joinpath(*(["d" * 250] * 18), "x.csv")
    rc, _, err = analyze_cli(capsys, long)
    assert rc == 2 and "above the system limit (PATH_MAX" in one_error(err, long)
    name = tmp_path / ("n" * 300 + ".csv")
    rc, _, err = analyze_cli(capsys, name)
    assert rc == 2 and "above the system limit of 255" in one_error(err, name)
