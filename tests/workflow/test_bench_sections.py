"""The bench sections issue 13 added still run end to end (their figures are speed claims, so only
their keys and what they stored are checked here, never a time)."""

from __future__ import annotations

from puckapp.cli.bench_study import bench_study
from puckapp.cli.bench_watch import bench_watch


def test_the_watch_section_runs_and_stores_every_file():
    r = bench_watch(runs=2)
    assert r["watch_files"] == 2 and r["watch_stored"] == 4
    assert {"watch_latency_ms", "watch_import_ms", "watch_latency_over_import", "watch_settle_s"} <= set(r)


def test_the_study_section_measures_its_own_process():
    """The study runs in a child process, so its peak memory is not the earlier sections' peak."""
    r = bench_study(n_players=1, per_player=6)
    assert r["study_shots"] == 6 and r["study_ok"] == 6
    assert 0 < r["study_peak_rss_mb"] < 500
    assert r["study_peak_rss_with_reader_mb"] >= r["study_peak_rss_mb"]
