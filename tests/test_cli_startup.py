"""`puckapp` starts lazily: --version imports no science, a command imports only its own module."""

from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys

from puckapp.cli import main as cli_main


def test_every_command_maps_to_the_module_that_registers_it():
    seen = {}
    for name in cli_main.COMMAND_MODULES:
        p = argparse.ArgumentParser()
        sub = p.add_subparsers(dest="c")
        importlib.import_module(name).register(sub)
        seen.update({command: name for command in sub.choices})
    assert seen == cli_main.COMMANDS


def test_version_and_one_command_import_only_what_they_need():
    code = ("import sys; from puckapp.cli.main import main; main(['--version']);"
            "print(sorted(m for m in ('numpy', 'scipy', 'argparse', 'puckapp.physics') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.splitlines() == [f"puckapp {cli_main.__version__}", "[]"]
    code = ("import json, sys; from puckapp.cli.main import build_parser; build_parser('simulate');"
            "print(json.dumps(sorted(m for m in sys.modules if m.startswith('puckapp.cli.'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = json.loads(out)
    assert "puckapp.cli.simulate" in loaded
    assert not {"puckapp.cli.calibrate_cmd", "puckapp.cli.store_cmds", "puckapp.cli.fmu_cmd"} & set(loaded)


def test_command_word_skips_the_global_data_option():
    assert cli_main._command_of(["--data", "/x", "analyze", "f.csv"]) == "analyze"
    assert cli_main._command_of(["--data=/x", "doctor"]) == "doctor"
    assert cli_main._command_of(["--help"]) is None
    assert cli_main._command_of([]) is None
