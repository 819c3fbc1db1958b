"""`puckapp doctor`: check a data directory for damage and, with --repair, repair what can be repaired."""

from __future__ import annotations

import argparse

from puckapp import jsontext


def register(sub) -> None:
    p = sub.add_parser(
        "doctor", help="check the store for damage (and --repair it)",
        description="Check the data directory: SQLite integrity_check and foreign keys, the schema, the JSON "
                    "of every shot row, every shot's capture copy (present, sha256 as stored), leftovers of "
                    "interrupted imports, each shot's assignment file, partial captures and a data "
                    "directory others can read. With --repair: salvage a structurally damaged database into a new "
                    "file (the damaged one is kept beside it), start a new one when it is lost or unreadable, "
                    "rebuild lost shots from the captures and their assignment files, re-analyse shots whose "
                    "stored results cannot be read from their stored captures, and remove temp files; what "
                    "cannot be recovered is listed. Exit 0 when the store is "
                    "healthy (after repair), 1 when problems remain, 2 when it cannot be checked.")
    p.add_argument("--repair", action="store_true", help="repair what can be repaired")
    p.add_argument("--data", metavar="DIR", default=None,
                   help="data directory (default: $PUCKAPP_DATA or the platform user data dir)")
    p.add_argument("--store", metavar="URL", default=None,
                   help="check a PostgreSQL store instead (foreign keys, row JSON, every capture's sha256)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from puckapp.display import printable
    from puckapp.store.db import resolve_data_dir
    from puckapp.store.doctor import check_store, repair_store, summary_lines

    from puckapp.store.engine import store_target

    url = store_target(args.store, args.data)
    if url is not None:
        from puckapp.store.doctor_pg import check_pg_store

        report = check_pg_store(url)
        if args.json:
            print(jsontext.dumps(report.to_json()))
        else:
            for line in summary_lines(report):
                print(printable(line))
        return 0 if report.healthy else 1
    path = resolve_data_dir(args.data)
    report = repair_store(path) if args.repair else check_store(path)
    if args.json:
        print(jsontext.dumps(report.to_json()))
    else:
        for line in summary_lines(report):
            print(printable(line))
        if not report.healthy and not args.repair and any(f.repairable for f in report.findings):
            print(f"run `puckapp doctor --repair --data {printable(path)}` to repair the repairable problems")
    return 0 if report.healthy else 1
