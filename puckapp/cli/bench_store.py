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


def _run_engines(targets: dict[str, str], rows: list[dict], reports: Path) -> dict[str, dict]:
    """Import the study into every engine and write its reports, interleaved (each group of files,
    then each report, on one engine then the other) so that a change of machine load between the
    two halves does not show as a difference between engines."""
    from puckapp.report.build import write_player_report
    from puckapp.store import TargetSpec, add_player, create_session, open_store
    from puckapp.store.importer import import_captures

    out = {name: {"import_s": 0.0, "reports_s": 0.0, "ok": 0} for name in targets}
    stores = {name: open_store(t) for name, t in targets.items()}
    try:
        groups: dict = {}
        for r in rows:
            groups.setdefault((r["player"], r["shot_type"], r["target"]), []).append(r["path"])
        sessions = {}
        for name, store in stores.items():
            t0 = time.perf_counter()
            for p in sorted({(r["player"], r["hand"]) for r in rows}):
                add_player(store, *p)
            sessions[name] = create_session(store, date="2026-12-13", reference_marker="REF", targets=[
                TargetSpec("near", (2.0, 6.0, 0.76)), TargetSpec("far", (2.0, 13.5, 0.76))]).id
            out[name]["import_s"] += time.perf_counter() - t0
        for (player, kind, target_name), files in groups.items():
            for name, store in stores.items():
                t0 = time.perf_counter()
                res = import_captures(store, files, session_id=sessions[name], player=player, shot_type=kind,
                                      target=target_name)
                out[name]["import_s"] += time.perf_counter() - t0
                out[name]["ok"] += sum(o.status == "ok" for o in res)
        for player in sorted({r["player"] for r in rows}):
            for name, store in stores.items():
                t0 = time.perf_counter()
                write_player_report(store, player, sessions[name], reports / name / f"{player}.pdf")
                out[name]["reports_s"] += time.perf_counter() - t0
    finally:
        for store in stores.values():
            store.close()
    return out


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
            both = _run_engines({"sqlite": str(tmp_path / "data"), "postgresql": url}, rows, tmp_path / "reports")
            lite, pg = both["sqlite"], both["postgresql"]
        finally:
            if server is not None:
                server.cleanup()
    return {"store_shots": len(rows), "store_ok_sqlite": lite["ok"], "store_ok_postgresql": pg["ok"],
            "store_sqlite_import_s": lite["import_s"], "store_postgresql_import_s": pg["import_s"],
            "store_import_ratio_pg_over_sqlite": pg["import_s"] / lite["import_s"],
            "store_sqlite_reports_s": lite["reports_s"], "store_postgresql_reports_s": pg["reports_s"],
            "store_reports_ratio_pg_over_sqlite": pg["reports_s"] / lite["reports_s"]}
