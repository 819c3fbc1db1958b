"""Headless `puckapp watch`: a file begun while one player was up keeps that player when a watcher
restarted for the next player (the headless way to switch) sees it finished; `first_seen` says so.
Deleting the watched session stops the watcher with a reason."""

from __future__ import annotations

import signal

from puckapp.cli.main import main
from puckapp.store import list_shots, open_store
from tests.workflow.test_watch_cli import DEMO, Watch, data  # noqa: F401 - fixture
import sys

ALEX = ["--session", "1", "--player", "Alex Tremblay", "--shot-type", "wrist", "--target", "near"]
SAM = ["--session", "1", "--player", "Sam Okafor", "--shot-type", "slap", "--target", "near"]


def _watch(d, folder, who):
    return Watch([sys.executable, "-m", "puckapp", "watch", str(folder), *who, "--data", str(d),
                  "--settle", "0.3", "--poll", "0.05", "--json"])


def test_a_player_change_between_a_files_halves_keeps_the_first_seen_assignment(data, capsys):
    d, folder = data
    assert main(["--data", str(d), "player", "add", "Sam Okafor", "--hand", "R"]) == 0
    capsys.readouterr()
    src = next(DEMO.glob("s1_alex_wrist_near_02.tsv"))
    lines = src.read_bytes().splitlines(keepends=True)
    take = folder / "take_11.tsv"
    w = _watch(d, folder, ALEX)
    try:
        w.until(lambda: any("watching" in e for e in w.err))
        take.write_bytes(b"".join(lines[: len(lines) // 2]))  # the first half, while Alex is up
        w.until(lambda: len(w.outcomes()) >= 1)
    finally:
        assert w.stop(signal.SIGINT) == 0
    first = w.outcomes()[0]
    assert first["first_seen"]["player"] == "Alex Tremblay" and first["first_seen"]["size"] > 0
    # the player changes (the next watcher is Sam's) and then the exporter finishes the file
    w2 = _watch(d, folder, SAM)
    try:
        w2.until(lambda: any("watching" in e for e in w2.err))
        with open(take, "ab") as fh:
            fh.write(b"".join(lines[len(lines) // 2:]))
        w2.until(lambda: any(o["status"] in ("ok", "excluded") for o in w2.outcomes()))
        fresh = next(DEMO.glob("s1_alex_wrist_near_03.*"))
        new = "take_12" + fresh.suffix
        (folder / new).write_bytes(fresh.read_bytes())  # a new file: Sam's
        w2.until(lambda: any(o["file"].endswith(new) for o in w2.outcomes()))
    finally:
        assert w2.stop(signal.SIGINT) == 0
    done = {o["file"].rsplit("/", 1)[-1]: o for o in w2.outcomes() if o["status"] in ("ok", "excluded")}
    assert done["take_11.tsv"]["player"] == "Alex Tremblay"
    assert done["take_11.tsv"]["first_seen"] == first["first_seen"]
    assert done[new]["player"] == "Sam Okafor" and done[new]["first_seen"]["player"] == "Sam Okafor"
    with open_store(d) as store:
        shots = {s.original_name: (s.player, s.shot_type) for s in list_shots(store)}
    assert shots == {"take_11.tsv": ("Alex Tremblay", "wrist"), new: ("Sam Okafor", "slap")}


def test_deleting_the_watched_session_stops_the_watcher_and_says_why(data, capsys):
    d, folder = data
    w = _watch(d, folder, ALEX)
    w.until(lambda: any("watching" in e for e in w.err))
    assert main(["--data", str(d), "session", "delete", "1", "--yes"]) == 0
    code = w.proc.wait(60)
    w.until(lambda: any("session 1 was deleted" in e for e in w.err))
    assert code == 1
