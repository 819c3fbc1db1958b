"""Fuzz every capture reader through `puckapp analyze` (issue 13): no crash, hang, traceback or
"unexpected"; every failure one line on stderr with exit 2.

CI runs a few seeded cases per format (seconds, a generous hang limit so a loaded machine cannot
fail it); `python -m pytest tests/fuzz --long -s` runs 2000 per format with the 10 s hang limit and
prints the table. The harness itself is tests/fuzz/driver.py (mutators.py holds the damage).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

DRIVER = Path(__file__).with_name("driver.py")
ROOT = Path(__file__).resolve().parents[2]


def run_driver(tmp_path: Path, cases: int, seed: int, hang_s: float, jobs: int = 1,
               formats: str = "c3d,vicon-csv,qtm-tsv") -> dict:
    out = tmp_path / f"fuzz-{formats.replace(',', '_')}.json"
    proc = subprocess.run([sys.executable, str(DRIVER), "--cases", str(cases), "--seed", str(seed),
                           "--formats", formats,
                           "--hang-s", str(hang_s), "--jobs", str(jobs), "--out", str(out),
                           "--keep", str(tmp_path / "failures"), "--progress"],
                          capture_output=True, text=True, cwd=ROOT, timeout=None)
    print(proc.stdout)
    assert out.exists(), proc.stderr[-3000:]
    return json.loads(out.read_text())


def check(report: dict) -> None:
    failures = report["failures"]
    shown = "\n".join(f"{f['class']} {f['fmt']} {f['case']} {f['seconds']}s rc={f['rc']}: {f['stderr'][:200]}"
                      for f in failures[:20])
    assert not failures, shown
    for fmt, row in report["table"].items():
        assert row["crash"] == row["hang"] == row["traceback"] == row["noisy"] == row["memory"] == 0, (fmt, row)
        assert row.get("invalid_json", 0) == 0, (fmt, row)


def test_fuzz_short(tmp_path):
    report = run_driver(tmp_path, cases=8, seed=20260101, hang_s=120.0)
    assert set(report["table"]) == {"c3d", "vicon-csv", "qtm-tsv"}
    assert all(row["cases"] == 8 for row in report["table"].values())
    check(report)


def test_the_classifier_catches_what_it_must():
    sys.path.insert(0, str(DRIVER.parent))
    from driver import classify

    f = "/x/f.csv"
    ok_err = f"puckapp: error: {f}: bad\n"
    assert classify(f, 2, None, False, "", ok_err, 100, 1024) == "clean_error"
    assert classify(f, 0, None, False, '{"status": "ok"}\n', "", 100, 1024) == "success"
    assert classify(f, None, 11, False, "", "", 100, 1024) == "crash"
    assert classify(f, None, None, True, "", "", 100, 1024) == "hang"
    assert classify(f, 1, None, False, "", "puckapp: error: unexpected ValueError: x\n", 100, 1024) == "traceback"
    assert classify(f, 2, None, False, "", ok_err + "RuntimeWarning: overflow\n", 100, 1024) == "noisy"
    assert classify(f, 0, None, False, '{"status": "ok"}\n', "warning\n", 100, 1024) == "noisy"
    assert classify(f, 2, None, False, "", ok_err, 5000, 1024) == "memory"


EXTRA = "c3d-structure,text-numbers,markerset,options"  # issue 22's mutators (tests/fuzz/mutators22.py)


def test_fuzz_short_issue22_mutators(tmp_path):
    report = run_driver(tmp_path, cases=3, seed=20261218, hang_s=120.0, formats=EXTRA)
    assert set(report["table"]) == set(EXTRA.split(","))
    check(report)


def test_the_classifier_refuses_nan_in_json():
    sys.path.insert(0, str(DRIVER.parent))
    from driver import classify

    assert classify("/x/f.csv", 0, None, False, '{"x": NaN}\n', "", 100, 1024) == "invalid_json"
    assert classify("/x/f.csv", 0, None, False, '{"x": Infinity}\n', "", 100, 1024) == "invalid_json"


def test_the_structure_mutator_rebuilds_a_c3d_that_still_reads():
    """parse + build with no mutation gives a file puckapp reads as the original (the mutations then
    reach the checks behind the structural ones)."""
    sys.path.insert(0, str(DRIVER.parent))
    import tempfile

    import mutators22

    from puckapp.capture.io import read_capture

    src = ROOT / "tests" / "fixtures" / "pyomeca" / "markers_analogs.c3d"
    raw = src.read_bytes()
    rebuilt = mutators22.build(mutators22.parse(raw))
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "r.c3d"
        p.write_bytes(rebuilt)
        a, b = read_capture(src), read_capture(p)
    assert a.labels == b.labels and a.n_frames == b.n_frames


@pytest.mark.long
def test_fuzz_long(tmp_path):
    report = run_driver(tmp_path, cases=2000, seed=13, hang_s=10.0, jobs=2)
    check(report)


@pytest.mark.long
def test_fuzz_long_issue22(tmp_path):
    report = run_driver(tmp_path, cases=2000, seed=22, hang_s=10.0, jobs=2, formats=EXTRA)
    check(report)
