"""The core runs without Textual, and the import contracts (pyproject [tool.importlinter]) hold."""

from __future__ import annotations

import re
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


_DRIVER_IMPORT = re.compile(r"^\s*(import|from)\s+(sqlite3|psycopg2?|psycopg_pool|sqlalchemy)\b")
_RAW_SQL = re.compile(r"\.execute(many|script)?\(|\.conn\b|\b(SELECT|INSERT INTO|UPDATE|DELETE FROM)\s+[\w*(]"
                      r"[^\"']*\b(FROM|SET|VALUES|WHERE)\b")


def _outside_store():
    for path in sorted((ROOT / "puckapp").rglob("*.py")):
        if "store" not in path.relative_to(ROOT / "puckapp").parts[:1]:
            yield path


def test_no_database_driver_outside_the_store():
    bad = [f"{p.relative_to(ROOT)}:{i}" for p in _outside_store()
           for i, line in enumerate(p.read_text().splitlines(), 1) if _DRIVER_IMPORT.match(line)]
    assert not bad, f"driver imports outside puckapp/store: {bad}"
    proc = subprocess.run(["grep", "-rn", r"import sqlite3\|import psycopg", "puckapp"], capture_output=True,
                          text=True, cwd=ROOT)
    assert [ln for ln in proc.stdout.splitlines() if not ln.startswith("puckapp/store/")] == []


def test_no_raw_sql_outside_the_store():
    bad = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}" for p in _outside_store()
           for i, line in enumerate(p.read_text().splitlines(), 1) if _RAW_SQL.search(line)]
    assert not bad, "SQL outside puckapp/store (add a store function instead):\n" + "\n".join(bad)


def test_the_driver_contract_catches_a_driver_import(tmp_path):
    """The import-linter contract is not vacuous: a copy of the package with a CLI module importing
    sqlite3 breaks it."""
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    shutil.copytree(ROOT / "puckapp", tmp_path / "puckapp", ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    with open(tmp_path / "puckapp" / "cli" / "common.py", "a") as f:
        f.write("\nimport sqlite3  # noqa\n")
    proc = subprocess.run([exe, "--config", str(tmp_path / "pyproject.toml")], capture_output=True, text=True,
                          cwd=tmp_path, env={**__import__("os").environ, "PYTHONPATH": str(tmp_path)})
    assert proc.returncode != 0 and "Only the store talks to a database driver BROKEN" in proc.stdout, proc.stdout
