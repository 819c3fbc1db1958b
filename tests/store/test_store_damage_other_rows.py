"""Damage outside the shots table: a damaged audit entry, remembered setting or model profile is
found by doctor, repaired where it can be, and never turns a command into an unexpected error."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from puckapp.cli.main import main
from puckapp.store import add_player, create_session, open_store, set_settings
from puckapp.store.doctor import check_store, repair_store
from puckapp.store.models import TargetSpec
from puckapp.store.profiles import add_profile, list_profiles

PARAMS = {"cl_scale": 1.2, "cd_scale": 1.0, "cm_scale": 1.0, "magnus": True, "magnus_k": 0.2}


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture()
def data(tmp_path) -> Path:
    """A store with a player, a session on profile 'rink', a spare profile and a remembered setting."""
    d = tmp_path / "data"
    with open_store(d) as store:
        add_player(store, "Alex Tremblay", "L")
        add_profile(store, "rink", PARAMS, fit={"n_shots": 12}, session_ids=[1], n_shots=12)
        add_profile(store, "spare", PARAMS, fit={}, session_ids=[], n_shots=0)
        create_session(store, date="2026-12-01", targets=[TargetSpec("near", (2.0, 6.0, 0.76))], profile="rink")
        set_settings(store, {"last_player": "Alex Tremblay", "reports_folder": "/tmp/r"})
    return d


def _sql(data: Path, statement: str) -> None:
    conn = sqlite3.connect(data / "puckapp.sqlite3")
    conn.execute(statement)
    conn.commit()
    conn.close()


def test_a_damaged_audit_entry_is_listed_found_and_repaired(data, capsys):
    _sql(data, "UPDATE audit_log SET details_json = '{bad', entity_ids_json = '[1,' WHERE action = 'player.add'")
    rc, out, err = run(capsys, "audit", "--data", data)
    assert rc == 0 and "added player Alex Tremblay" in out and not err
    rc, out, _ = run(capsys, "audit", "--json", "--data", data)
    entry = next(e for e in map(json.loads, out.splitlines()) if e["action"] == "player.add") \
        if not out.lstrip().startswith("[") else next(e for e in json.loads(out) if e["action"] == "player.add")
    assert entry["details"] == {"damaged": "{bad"} and entry["entity_ids"] == []
    report = check_store(data)
    assert not report.healthy
    [finding] = [f for f in report.findings if f.table == "audit_log"]
    assert finding.repairable and "entity_ids_json is not valid JSON" in finding.message
    after = repair_store(data)
    assert after.healthy, after.findings
    conn = sqlite3.connect(data / "puckapp.sqlite3")
    ids, details = conn.execute("SELECT entity_ids_json, details_json FROM audit_log WHERE action = 'player.add'"
                                ).fetchone()
    assert json.loads(ids) == [] and json.loads(details) == {"damaged": "{bad"}  # the raw text is kept
    assert conn.execute("SELECT count(*) FROM audit_log WHERE action = 'doctor.repair'").fetchone()[0] == 1


def test_a_damaged_setting_is_as_if_never_made_and_doctor_forgets_it(data, capsys):
    _sql(data, "UPDATE settings SET value_json = '[bad' WHERE key = 'last_player'")
    from puckapp.store import all_settings, get_setting

    with open_store(data) as store:
        assert get_setting(store, "last_player", "nobody") == "nobody"
        assert all_settings(store) == {"reports_folder": "/tmp/r"}
    [finding] = [f for f in check_store(data).findings if f.table == "settings"]
    assert finding.row_id == "last_player" and finding.repairable
    assert repair_store(data).healthy
    with open_store(data) as store:
        assert all_settings(store) == {"reports_folder": "/tmp/r"}


def test_a_profile_with_damaged_statistics_is_repaired_and_keeps_its_parameters(data, capsys):
    _sql(data, "UPDATE profiles SET fit_json = '{bad' WHERE name = 'rink'")
    rc, out, err = run(capsys, "profile", "list", "--data", data)
    assert rc == 0 and "spare" in out and "'rink' is damaged" in err and "puckapp doctor" in err
    rc, out, err = run(capsys, "session", "show", "1", "--data", data)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "model profile 1 'rink' is damaged" in err
    [finding] = [f for f in check_store(data).findings if f.table == "profiles"]
    assert finding.repairable and "fit_json" in finding.message
    assert repair_store(data).healthy
    rc, out, err = run(capsys, "profile", "show", "rink", "--json", "--data", data)
    assert rc == 0 and json.loads(out)["parameters"]["cl_scale"] == 1.2 and json.loads(out)["fit"] == {}


def test_a_profile_with_lost_parameters_is_reported_and_can_be_replaced_or_deleted(data, capsys):
    _sql(data, "UPDATE profiles SET parameters_json = '{bad'")
    report = check_store(data)
    lost = [f for f in report.findings if f.table == "profiles"]
    assert len(lost) == 2 and not any(f.repairable for f in lost)
    assert "--replace" in lost[0].message
    assert not repair_store(data).healthy  # nothing to guess the parameters from
    with pytest.warns(Warning):
        assert list_profiles(open_store(data)) == []
    # Using it is a one-line error, nothing is changed.
    rc, _, err = run(capsys, "rerun", "--session", "1", "--profile", "rink", "--data", data)
    assert rc == 2 and "'rink' is damaged" in err and "unexpected" not in err
    # A new calibration may replace it (by name, keeping its id), and a damaged spare can be deleted.
    with open_store(data) as store:
        add_profile(store, "rink", PARAMS | {"cl_scale": 1.3}, session_ids=[1], n_shots=12, replace=True)
    rc, out, err = run(capsys, "profile", "delete", "spare", "--data", data)
    assert rc == 0, err
    rc, out, _ = run(capsys, "session", "show", "1", "--json", "--data", data)
    assert rc == 0 and "1.3" in out
    assert check_store(data).healthy


def test_output_to_a_closed_pipe_stops_quietly(data):
    """`puckapp audit | head -1`: no traceback, no 'unexpected' error, the SIGPIPE exit status."""
    with open_store(data) as store:
        for i in range(1500):  # about 150 kB of audit lines: more than a pipe holds
            add_player(store, f"Player {i:04d}", "R")
    proc = subprocess.Popen([sys.executable, "-m", "puckapp", "audit", "--limit", "2000", "--data", str(data)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None
    proc.stdout.readline()
    proc.stdout.close()
    assert proc.stderr is not None
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=60) == 141 and err == "", err
