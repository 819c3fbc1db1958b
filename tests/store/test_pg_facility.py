"""One PostgreSQL store for a whole facility (issue 18), as processes: several watchers and an import
at once, the server stopping mid-watch, `store copy`, the read-only role, passwords refused.

A real PostgreSQL server (tests/pgserver.py) runs for the test session; each test has its own
database. Waits are on conditions with generous timeouts, never on durations."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DEMO = REPO / "sessions" / "demo" / "captures"
ENV = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
ENV.pop("PUCKAPP_STORE", None)
PLAYERS = ("Alex Tremblay", "Sam Okafor", "Jo Lindqvist", "Dana Roy")


def cli(*argv: str, check: bool = True) -> subprocess.CompletedProcess:
    p = subprocess.run([sys.executable, "-m", "puckapp", *argv], capture_output=True, text=True, env=ENV,
                       cwd=REPO, timeout=600)
    if check and p.returncode != 0:
        raise AssertionError(f"puckapp {' '.join(argv)} -> {p.returncode}: {p.stderr}")
    return p


class Watch:
    """A running `puckapp watch --json` whose stdout / stderr lines are collected as they come."""

    def __init__(self, argv: list[str]) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "puckapp", *argv], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=ENV, cwd=REPO)
        self.out: list[str] = []
        self.err: list[str] = []
        self._threads = [threading.Thread(target=self._read, args=(s, dst), daemon=True)
                         for s, dst in ((self.proc.stdout, self.out), (self.proc.stderr, self.err))]
        for t in self._threads:
            t.start()

    @staticmethod
    def _read(stream, dst: list[str]) -> None:
        for line in stream:
            dst.append(line.rstrip("\n"))

    def outcomes(self) -> list[dict]:
        return [json.loads(line) for line in list(self.out) if line.startswith("{")]

    def until(self, cond, timeout: float = 300.0) -> None:
        end = time.monotonic() + timeout
        while not cond():
            if self.proc.poll() is not None:
                time.sleep(0.3)
                if cond():
                    return
                raise AssertionError(f"watch ended ({self.proc.returncode}): {self.out} {self.err}")
            if time.monotonic() > end:
                raise AssertionError(f"condition not met: {self.out[-5:]} {self.err[-5:]}")
            time.sleep(0.05)

    def stop(self, sig: int = signal.SIGTERM) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        code = self.proc.wait(120)
        for t in self._threads:
            t.join(10)
        return code


def setup_store(url: str, players=PLAYERS[:1]) -> None:
    cli("--store", url, "store", "init")
    for name in players:
        cli("player", "add", name, "--hand", "L", "--store", url)
    cli("session", "new", "--date", "2026-11-14", "--reference-marker", "REF", "--target", "near:2,6,0.76",
        "--store", url)


def watch(url: str, folder: Path, player: str) -> Watch:
    return Watch(["watch", str(folder), "--session", "1", "--player", player, "--shot-type", "wrist",
                  "--target", "near", "--store", url, "--settle", "0.3", "--poll", "0.05", "--json"])


def shots(url: str) -> list[dict]:
    return json.loads(cli("shot", "list", "--session", "1", "--store", url, "--json").stdout)


def drop(src: Path, folder: Path) -> None:
    """Put a capture into a watched folder the way an exporter should: written aside, then renamed."""
    tmp = folder / f".{src.name}.part"
    shutil.copyfile(src, tmp)
    os.replace(tmp, folder / src.name)


def test_three_watchers_and_an_import_on_one_store(pg_url: str, tmp_path: Path) -> None:
    setup_store(pg_url, PLAYERS)
    files = sorted(DEMO.iterdir())[:59]
    lanes = [files[0:15], files[15:30], files[30:45]]
    imported = files[45:59]
    twice = lanes[0][3]  # this capture lands on two PCs
    lanes[1].append(twice)
    folders = [tmp_path / f"lane{i}" for i in range(3)]
    for f in folders:
        f.mkdir()
    watchers = [watch(pg_url, f, PLAYERS[i]) for i, f in enumerate(folders)]
    try:
        for w in watchers:
            w.until(lambda w=w: any("watching" in line for line in w.err))
        imp_dir = tmp_path / "import"
        imp_dir.mkdir()
        for f in imported:
            shutil.copyfile(f, imp_dir / f.name)
        importer = subprocess.Popen([sys.executable, "-m", "puckapp", "import", str(imp_dir), "--session", "1",
                                     "--player", PLAYERS[3], "--shot-type", "wrist", "--target", "near",
                                     "--store", pg_url], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True, env=ENV, cwd=REPO)
        for i in range(15):
            for lane, folder in zip(lanes, folders):
                drop(lane[i], folder)
        drop(lanes[1][15], folders[1])
        out, err = importer.communicate(timeout=600)
        assert importer.returncode == 0, err
        counts = [15, 16, 15]
        for w, n in zip(watchers, counts):
            w.until(lambda w=w, n=n: len(w.outcomes()) >= n)
    finally:
        codes = [w.stop() for w in watchers]
    assert codes == [0, 0, 0]
    outcomes = [o for w in watchers for o in w.outcomes()]
    assert len(outcomes) == 46
    assert [o["status"] for o in outcomes].count("duplicate") == 1
    dup = next(o for o in outcomes if o["status"] == "duplicate")
    assert Path(dup["file"]).name == twice.name
    stored = shots(pg_url)
    assert len(stored) == 59 == len({s["capture_sha256"] for s in stored})
    lane_of = {f.name: PLAYERS[i] for i, lane in enumerate(lanes) for f in lane}
    lane_of.update({f.name: PLAYERS[3] for f in imported})
    for s in stored:
        if s["original_name"] == twice.name:
            assert s["player"] in (PLAYERS[0], PLAYERS[1])
        else:
            assert s["player"] == lane_of[s["original_name"]], s
    assert sorted(s["id"] for s in stored) == list(range(1, 60))  # ids from the database, no gaps
    hosts = {e.get("host") for e in json.loads(cli("audit", "--store", pg_url, "--json").stdout)}
    assert hosts == {os.uname().nodename}


def stored_outcomes(w: Watch) -> list[dict]:
    return [o for o in w.outcomes() if o["status"] in ("ok", "excluded")]


def test_server_stopped_mid_watch(pg_server, pg_url: str, tmp_path: Path) -> None:
    setup_store(pg_url)
    files = sorted(DEMO.iterdir())[60:67]
    folder = tmp_path / "lane"
    folder.mkdir()
    w = watch(pg_url, folder, PLAYERS[0])
    try:
        w.until(lambda: any("watching" in line for line in w.err))
        for f in files[:2]:
            drop(f, folder)
        w.until(lambda: len(stored_outcomes(w)) == 2)
        pg_server.stop("fast")
        try:
            for f in files[2:]:
                drop(f, folder)
            w.until(lambda: len([o for o in w.outcomes() if o["status"] == "waiting"]) == 5)
            w.until(lambda: any("unreachable" in line for line in w.err))
        finally:
            pg_server.start()
        w.until(lambda: len(stored_outcomes(w)) == 7)
        w.until(lambda: any("the store is back" in line for line in w.err))
    finally:
        code = w.stop(signal.SIGTERM)
    assert code == 0
    waiting = [o for o in w.outcomes() if o["status"] == "waiting"]
    assert sorted(Path(o["file"]).name for o in waiting) == sorted(f.name for f in files[2:])
    assert all(not o["final"] and o["shot_id"] is None for o in waiting)
    stored = shots(pg_url)
    assert sorted(s["original_name"] for s in stored) == sorted(f.name for f in files)
    assert len({s["capture_sha256"] for s in stored}) == 7
    assert sorted(o["shot_id"] for o in stored_outcomes(w)) == sorted(s["id"] for s in stored)


def test_store_copy_gives_the_same_reports(pg_url: str, tmp_path: Path) -> None:
    data = tmp_path / "sqlite"
    cli("--data", str(data), "player", "add", "Alex Tremblay", "--hand", "L")
    cli("--data", str(data), "session", "new", "--date", "2026-11-14", "--reference-marker", "REF",
        "--target", "near:2,6,0.76", "--target", "far:-1,9,0.5")
    picks = sorted(DEMO.glob("s1_alex_wrist_near_*"))[:8] + sorted(DEMO.glob("s1_alex_slap_far_*"))[:6]
    near, far = tmp_path / "near", tmp_path / "far"
    near.mkdir(), far.mkdir()
    for f in picks:
        shutil.copyfile(f, (near if "near" in f.name else far) / f.name)
    cli("--data", str(data), "import", str(near), "--session", "1", "--player", "Alex Tremblay",
        "--shot-type", "wrist", "--target", "near")
    cli("--data", str(data), "import", str(far), "--session", "1", "--player", "Alex Tremblay",
        "--shot-type", "slap", "--target", "far")
    cli("--data", str(data), "shot", "exclude", "2", "--reason", "stick hit the markers")
    out = json.loads(cli("store", "copy", "--from", str(data), "--to", pg_url, "--json").stdout)
    assert out["shots"] == out["captures"] >= 12 and out["verified"] is True
    a = json.loads(cli("store", "status", "--data", str(data), "--json").stdout)
    b = json.loads(cli("store", "status", "--store", pg_url, "--json").stdout)
    keys = ("players", "sessions", "shots", "captures", "schema_version")
    assert [a[k] for k in keys] == [b[k] for k in keys] and (a["engine"], b["engine"]) == ("sqlite", "postgresql")
    for argv in (["--player", "Alex Tremblay", "--staff"], ["--session", "1", "--summary"]):
        ra = cli("report", *argv, "--no-pdf", "--json", "--data", str(data)).stdout
        rb = cli("report", *argv, "--no-pdf", "--json", "--store", pg_url).stdout
        assert json.loads(ra) == json.loads(rb) and ra == rb
    assert cli("audit", "--data", str(data), "--json").stdout.count('"id"') == \
        cli("audit", "--store", pg_url, "--json").stdout.count('"id"')
    again = cli("store", "copy", "--from", str(data), "--to", pg_url, check=False)
    assert again.returncode == 2 and "not empty" in again.stderr and again.stderr.count("\n") == 1
    doc = cli("doctor", "--store", pg_url, "--json", check=False)
    assert doc.returncode == 0, doc.stdout + doc.stderr
    assert json.loads(doc.stdout)["healthy"] is True


def test_reader_role_may_not_write(pg_server, pg_url: str, tmp_path: Path) -> None:
    setup_store(pg_url)
    folder = tmp_path / "caps"
    folder.mkdir()
    shutil.copyfile(sorted(DEMO.iterdir())[0], folder / "one.csv")
    cli("import", str(folder), "--session", "1", "--player", PLAYERS[0], "--shot-type", "wrist",
        "--target", "near", "--store", pg_url)
    out = json.loads(cli("store", "init", "--roles", "--store", pg_url, "--json").stdout)
    assert out["roles"] == ["puckapp_staff", "puckapp_reader"]
    reader = pg_url.replace("postgres@", "puckapp_reader@")
    staff = pg_url.replace("postgres@", "puckapp_staff@")
    p = cli("shot", "delete", "1", "--yes", "--store", reader, check=False)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "may only read" in p.stderr, p.stderr
    assert len(shots(reader)) == 1  # it may read, and nothing changed
    p = cli("player", "add", "Nope", "--hand", "R", "--store", reader, check=False)
    assert p.returncode == 2 and "may only read" in p.stderr
    cli("player", "add", "Staff Made", "--hand", "R", "--store", staff)  # the staff role may write
    assert cli("shot", "delete", "1", "--yes", "--store", staff).returncode == 0
    assert shots(pg_url) == []


@pytest.mark.parametrize("where", ["--store", "env"])
def test_password_in_url_refused(where: str, tmp_path: Path) -> None:
    url = "postgresql://staff:s3cretPW@127.0.0.1:1/puckapp"
    env = dict(ENV)
    argv = [sys.executable, "-m", "puckapp", "player", "list"]
    if where == "env":
        env["PUCKAPP_STORE"] = url
    else:
        argv += ["--store", url]
    p = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=REPO, timeout=120)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert ".pgpass" in p.stderr and "PGPASSFILE" in p.stderr and "s3cretPW" not in p.stderr + p.stdout
    p = subprocess.run([*argv[:3], "store", "status", "--store",
                        "postgresql://127.0.0.1:1/db?password=s3cretPW&sslmode=require"],
                       capture_output=True, text=True, env=ENV, cwd=REPO, timeout=120)
    assert p.returncode == 2 and "s3cretPW" not in p.stderr and ".pgpass" in p.stderr


def test_status_json_keys_and_uninitialised_store(pg_url: str) -> None:
    p = cli("store", "status", "--store", pg_url, "--json", check=False)
    assert p.returncode == 2 and "store init" in p.stderr and p.stderr.count("\n") == 1
    cli("store", "init", "--store", pg_url)
    out = json.loads(cli("--store", pg_url, "store", "status", "--json").stdout)
    assert {k: out[k] for k in ("engine", "schema_version", "players", "sessions", "shots", "captures")} == {
        "engine": "postgresql", "schema_version": out["schema_version"], "players": 0, "sessions": 0, "shots": 0,
        "captures": 0}
    from puckapp.store import LATEST_VERSION

    assert out["schema_version"] == LATEST_VERSION
    assert cli("store", "init", "--store", pg_url).returncode == 0  # again: nothing to migrate


def test_bench_store_section_runs_on_both_engines(pg_url: str, monkeypatch: pytest.MonkeyPatch) -> None:
    from puckapp.cli.bench_store import bench_store

    monkeypatch.setenv("PUCKAPP_BENCH_STORE", pg_url)
    r = bench_store(n_players=2, per_player=3)
    assert r["store_shots"] == 6 and r["store_ok_sqlite"] == r["store_ok_postgresql"] >= 5
    assert r["store_import_ratio_pg_over_sqlite"] == r["store_postgresql_import_s"] / r["store_sqlite_import_s"]
