"""The core runs without Textual, and the import contracts (pyproject [tool.importlinter]) hold."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE = ("physics", "capture", "store", "analysis", "report")


def test_core_runs_with_no_textual_in_sys_modules(tmp_path):
    code = f"""
import sys
import puckapp.physics, puckapp.capture, puckapp.store, puckapp.analysis, puckapp.report
import puckapp.store.importer, puckapp.store.watch, puckapp.report.build, puckapp.analysis.sensitivity
from puckapp.cli.demo import run_demo
from pathlib import Path
summary = run_demo(Path({str(ROOT / 'sessions' / 'demo')!r}), Path({str(tmp_path / 'data')!r}),
                   Path({str(tmp_path / 'r.pdf')!r}))
assert summary["outcomes"]["ok"] > 100, summary["outcomes"]
bad = sorted(m for m in sys.modules if m == "textual" or m.startswith("textual."))
assert not bad, bad
print("ok")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("ok")


def test_no_textual_import_statement_in_the_core():
    for pkg in CORE:
        for path in (ROOT / "puckapp" / pkg).rglob("*.py"):
            for line in path.read_text().splitlines():
                stripped = line.strip()
                assert not (stripped.startswith("import textual") or stripped.startswith("from textual")), path


def test_import_linter_contracts_hold():
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    proc = subprocess.run([exe, "--config", str(ROOT / "pyproject.toml")], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "broken" not in proc.stdout.lower() or " 0 broken" in proc.stdout.lower()
