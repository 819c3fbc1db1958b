"""Bench section `store`: the 360-shot study imported into SQLite and into PostgreSQL in the same run,
each engine's reports, and the ratio PostgreSQL / SQLite.

PostgreSQL: $PUCKAPP_BENCH_STORE (a URL of an empty database) if set, else a throwaway server
(initdb + pg_ctl, as in the tests). Skipped, saying why, when neither is available.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path


def _run_engine(target: str, rows: list[dict], reports: Path) -> dict:
    from puckapp.report.build import write_player_report
    from puckapp.store import TargetSpec, add_player, create_session, open_store
    from puckapp.store.importer import import_captures

    t0 = time.perf_counter()
    with open_store(target) as store:
        for p in sorted({(r["player"], r["hand"]) for r in rows}):
            add_player(store, *p)
        s = create_session(store, date="2026-12-13", reference_marker="REF",
                           targets=[TargetSpec("near", (2.0, 6.0, 0.76)), TargetSpec("far", (2.0, 13.5, 0.76))])
        groups: dict = {}
        for r in rows:
            groups.setdefault((r["player"], r["shot_type"], r["target"]), []).append(r["path"])
        ok = 0
        for (player, kind, target_name), files in groups.items():
            ok += sum(o.status == "ok" for o in import_captures(store, files, session_id=s.id, player=player,
                                                                shot_type=kind, target=target_name))
        t_import = time.perf_counter() - t0
        t1 = time.perf_counter()
        for player in sorted({r["player"] for r in rows}):
            write_player_report(store, player, s.id, reports / f"{player}.pdf")
        t_reports = time.perf_counter() - t1
    return {"import_s": t_import, "reports_s": t_reports, "ok": ok}


def bench_store(args=None, *, n_players: int = 9, per_player: int = 40) -> dict:
    """Import the study into each engine and write its reports; the PostgreSQL / SQLite ratios."""
    from puckapp.cli.bench_study import make_study
    from puckapp.store.admin import init_store

    server = None
    url = os.environ.get("PUCKAPP_BENCH_STORE", "").strip()
    with tempfile.TemporaryDirectory(prefix="puckapp-bench-store-") as tmp:
        tmp_path = Path(tmp)
        (tmp_path / "caps").mkdir()
        rows = make_study(tmp_path / "caps", n_players, per_player)
        try:
            if not url:
                from puckapp.store.pgtemp import PgServer, find_bin

                bindir = find_bin()
                if bindir is None:
                    return {"store_skipped": "no PostgreSQL server binaries (initdb, pg_ctl) found"}
                server = PgServer(bindir)
                server.start()
                url = server.new_database()
            init_store(url)
            lite = _run_engine(str(tmp_path / "data"), rows, tmp_path / "reports-sqlite")
            pg = _run_engine(url, rows, tmp_path / "reports-pg")
        finally:
            if server is not None:
                server.cleanup()
    return {"store_shots": len(rows), "store_ok_sqlite": lite["ok"], "store_ok_postgresql": pg["ok"],
            "store_sqlite_import_s": lite["import_s"], "store_postgresql_import_s": pg["import_s"],
            "store_import_ratio_pg_over_sqlite": pg["import_s"] / lite["import_s"],
            "store_sqlite_reports_s": lite["reports_s"], "store_postgresql_reports_s": pg["reports_s"],
            "store_reports_ratio_pg_over_sqlite": pg["reports_s"] / lite["reports_s"]}
