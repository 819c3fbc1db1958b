"""Issue 22, the readers and the command line: every number bounded where it is read, one line naming
the field; the C3D pre-check agrees with ezc3d; names and file names in any bytes; JSON always JSON.

ezc3d's public test files (GPL-3) are not shipped: the tests that use `read_NOTworking2.c3d` and
`Optotrak.c3d` look for them in $PUCKAPP_EZC3D_TESTFILES and skip when absent; synthetic files with
the same structural property (written with the repo's own writer) test the same rule always.
"""

from __future__ import annotations

import json
import os
import struct
import sys
from pathlib import Path

import pytest

from puckapp import jsontext
from puckapp.capture.c3d import write_c3d
from puckapp.capture.io import read_capture
from puckapp.capture.synth import synthesize_shot
from puckapp.cli.main import main
from puckapp.errors import PuckappError

ROOT = Path(__file__).resolve().parents[2]
HOSTILE = ROOT / "tests" / "fixtures" / "hostile"
GOOD_C3D = ROOT / "tests" / "fixtures" / "pyomeca" / "markers_analogs.c3d"
DEMO = ROOT / "sessions" / "demo" / "captures"
OFFSET = "2.0,6.0,0.76"
EZC3D_FILES = Path(os.environ.get("PUCKAPP_EZC3D_TESTFILES", "/nonexistent"))

sys.path.insert(0, str(ROOT / "tests" / "fuzz"))
import mutators22  # noqa: E402


def one_line(capsys, argv) -> str:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert rc == 2 and out == "", (rc, out, err)
    assert len(lines) == 1 and lines[0].startswith("puckapp: error: "), err
    assert "unexpected" not in err and "Traceback" not in err
    return lines[0]


# ------------------------------------------------------------------------------------ reproducers

@pytest.mark.parametrize("name", sorted(p.name for p in HOSTILE.iterdir() if p.suffix in (".c3d", ".tsv")))
def test_every_hostile_capture_gives_exit_2_and_one_line(capsys, name):
    line = one_line(capsys, ["analyze", HOSTILE / name, "--target-offset", OFFSET, "--json"])
    assert str(HOSTILE / name) in line


def test_the_inf_analog_count_names_the_field(capsys):
    line = one_line(capsys, ["analyze", HOSTILE / "c3d_analog_used_inf.c3d", "--target-offset", OFFSET])
    assert "ANALOG:USED is inf, not a whole number" in line


@pytest.mark.parametrize("argv, needle", [
    (["--marker-set", HOSTILE / "markerset_deep_nesting.json"], "nests 17 levels deep"),
    (["--marker-set", "/dev/zero"], "/dev/zero: marker-set file is larger than 1024 KiB"),
    (["--max-file-mb", "1e308"], "argument --max-file-mb: 1e+308 is out of range"),
    (["--max-file-mb", "1e9"], "argument --max-file-mb: 1e+09 MiB is outside"),
    (["--max-gap-frames", "1" + "0" * 400], "argument --max-gap-frames: not a whole number"),
    (["--max-wobble", "nan"], "argument --max-wobble: not a finite number"),
])
def test_hostile_options_give_one_line_naming_the_option(capsys, argv, needle):
    line = one_line(capsys, ["analyze", GOOD_C3D, "--target-offset", OFFSET, *argv])
    assert needle in line


@pytest.mark.parametrize("offset", ["1e308,1e308,1e308", "101,0,0", "nan,0,0"])
def test_a_target_offset_beyond_100_m_is_refused(capsys, offset):
    line = one_line(capsys, ["analyze", GOOD_C3D, "--target-offset", offset, "--json"])
    assert "argument --target-offset" in line


def test_marker_set_numbers_must_be_finite_and_small(tmp_path, capsys):
    cases = {
        "big_int.json": '{"markers": [{"position": [1' + "0" * 400 + ', 0, 0]}, {"position": [30, 0, 0]}, '
                        '{"position": [30, 40, 0]}]}',
        "nan.json": '{"markers": [{"position": [NaN, 0, 0]}]}',
        "far.json": '{"markers": [{"position": [1e5, 0, 0]}, {"position": [30, 0, 0]}, {"position": [0, 40, 0]}]}',
        "tolerance.json": '{"tolerance_mm": 1e308, "markers": []}',
        "name.json": '{"markers": [{"name": [[1]], "position": [0, 0, 0]}]}',
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        line = one_line(capsys, ["analyze", GOOD_C3D, "--target-offset", OFFSET, "--marker-set", tmp_path / name])
        assert str(tmp_path / name) in line, line


def test_json_output_is_always_json():
    text = jsontext.dumps({"a": float("nan"), "b": [float("inf"), -float("inf"), 1.5], "c": "x\udcffy"})
    assert json.loads(text, parse_constant=lambda c: pytest.fail(c)) == {"a": None, "b": [None, None, 1.5],
                                                                          "c": "x\\xffy"}


# ---------------------------------------------------------------------- C3D numbers and ezc3d

def _rebuilt(mutate) -> bytes:
    c = mutators22.parse(GOOD_C3D.read_bytes())
    mutate(c)
    return mutators22.build(c)


@pytest.mark.parametrize("group, name", [("POINT", "USED"), ("POINT", "DATA_START"), ("POINT", "FRAMES"),
                                         ("ANALOG", "USED"), ("ROTATION", "USED")])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), 3e38, 0.5])
def test_integer_c3d_parameters_stored_as_any_float_are_checked(tmp_path, group, name, value):
    def mutate(c):
        gid = mutators22._ensure_group(c, group)
        p = mutators22._param(c, group, name)
        if p is None:
            p = mutators22.Rec(False, gid, name.encode())
            c.records.append(p)
        p.ptype, p.dims, p.data = 4, [], struct.pack("<f", value)

    path = tmp_path / "f.c3d"
    path.write_bytes(_rebuilt(mutate))
    with pytest.raises(PuckappError) as info:
        read_capture(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    assert f"{group}:{name}" in message or "ROTATION" in message or "points" in message, message


def test_a_rebuilt_c3d_reads_like_the_original(tmp_path):
    path = tmp_path / "same.c3d"
    path.write_bytes(_rebuilt(lambda c: None))
    a, b = read_capture(GOOD_C3D), read_capture(path)
    assert a.labels == b.labels and (a.xyz[~(a.xyz != a.xyz)] == b.xyz[~(b.xyz != b.xyz)]).all()


def test_a_declared_block_count_running_into_the_data_is_read_as_ezc3d_does(tmp_path):
    """read_NOTworking2.c3d's property: the parameter section declares more blocks than its records
    use, and the data starts inside them; ezc3d reads from the header's data block."""
    def mutate(c):
        c.extra_blocks = 5

    path = tmp_path / "overlap.c3d"
    path.write_bytes(_rebuilt(mutate))
    raw = path.read_bytes()
    pstart = (raw[0] - 1) * 512
    data_block = struct.unpack("<H", raw[16:18])[0]
    assert data_block < raw[0] + raw[pstart + 2]  # the data block lies inside the declared section
    assert read_capture(path).n_frames == read_capture(GOOD_C3D).n_frames


def test_a_header_declaring_more_frames_than_the_file_holds_reads_the_whole_ones(tmp_path):
    """Optotrak.c3d's property: header and POINT:FRAMES say 1149 frames, the file holds 29."""
    sc = synthesize_shot(seed=4, reference_position=(-2.0, 1.5, 0.0), reference_label="REF", flight_s=0.12)
    short = sc.capture.__class__(path="", format="c3d", rate_hz=sc.capture.rate_hz, first_frame=0,
                                 labels=sc.capture.labels, xyz=sc.capture.xyz[:29])
    path = tmp_path / "opto.c3d"
    write_c3d(short, path)

    def mutate(c):
        c.head[8:10] = struct.pack("<H", 1149)
        p = mutators22._param(c, "POINT", "FRAMES")
        if p is not None and p.ptype == 2:
            p.data = struct.pack("<H", 1149)

    c = mutators22.parse(path.read_bytes())
    mutate(c)
    path.write_bytes(mutators22.build(c))
    cap = read_capture(path)
    # the 29 frames, and what the last 512-byte block's padding holds as whole frames (ezc3d reads those too)
    assert 29 <= cap.n_frames < 1149 and any("whole frames of the 1149" in n for n in cap.notes)
    import numpy as np

    np.testing.assert_allclose(cap.xyz[:29], short.xyz, atol=1e-6)


@pytest.mark.skipif(not EZC3D_FILES.is_dir(), reason="ezc3d's test files (GPL-3, not shipped) are not in "
                                                     "$PUCKAPP_EZC3D_TESTFILES")
@pytest.mark.parametrize("name, frames, points", [("read_NOTworking2.c3d", 670, 23), ("Optotrak.c3d", 29, 54)])
def test_the_real_ezc3d_files_read(name, frames, points):
    cap = read_capture(EZC3D_FILES / name)
    assert (cap.n_frames, cap.n_markers) == (frames, points)


def test_write_c3d_to_a_missing_folder_says_so(tmp_path):
    cap = read_capture(GOOD_C3D)
    with pytest.raises(PuckappError, match="folder .* does not exist"):
        write_c3d(cap, tmp_path / "missing" / "x.c3d")


# ------------------------------------------------------------------------- names and file names

def test_a_c3d_whose_file_name_is_not_utf8_is_read(tmp_path, capsys):
    name = os.fsdecode(b"take-\xff\xfe.c3d")
    path = tmp_path / name
    path.write_bytes((DEMO / "s1_alex_wrist_near_01.c3d").read_bytes())
    rc = main(["analyze", str(path), "--target-offset", OFFSET, "--json"])
    out, err = capsys.readouterr()
    assert rc == 0 and err == ""
    doc = json.loads(out)
    assert doc["status"] == "ok" and doc["file"].endswith("take-\\xff\\xfe.c3d")


def test_names_in_bytes_that_are_not_utf8_are_refused_and_normalised_names_are_told(tmp_path, capsys):
    data = tmp_path / "d"
    line = one_line(capsys, ["player", "add", os.fsdecode(b"bad\xffname"), "--hand", "L", "--data", data])
    assert "player name 'bad\\xffname' holds bytes that are not UTF-8" in line
    assert main(["player", "add", "Alex  ", "--hand", "L", "--data", str(data)]) == 0
    assert "(stored as 'Alex')" in capsys.readouterr().out
    assert main(["player", "add", "Rene\u0301", "--hand", "R", "--data", str(data)]) == 0
    assert "(stored as 'Ren\u00e9')" in capsys.readouterr().out


def test_session_geometry_is_bounded(tmp_path, capsys):
    data = tmp_path / "d"
    base = ["session", "new", "--date", "2026-01-01", "--data", data]
    assert "farther than 100 m" in one_line(capsys, [*base, "--target", "near:1e308,1e308,1e308"])
    assert "diameter 20 m is outside" in one_line(capsys, [*base, "--target", "near:0,6,0.7", "--target-diameter", "20"])
    assert "height 6 m is outside" in one_line(capsys, [*base, "--target", "near:0,6,0.7", "--target-height", "6"])
    assert main([*map(str, base), "--target", "near:0,6,0.7"]) == 0
    capsys.readouterr()
    assert "farther than 100 m" in one_line(capsys, ["session", "edit", "1", "--edit-target", "near:dy=1e308",
                                                     "--data", data])
