"""`puckapp export`: stored shots, one row each, as CSV, Parquet or JSON (columns: docs/export.md)."""

from __future__ import annotations

import argparse

from puckapp import jsontext
from puckapp.cli.store_cmds import add_data_argument, open_store_from_args, store_errors
from puckapp.errors import PuckappError


def register(sub) -> None:
    p = sub.add_parser(
        "export", help="export stored shots (one row each) as CSV, Parquet or JSON",
        description="Write every shot of a session, of a player, or of the whole store as one row: "
                    "player, hand, session, date, target, shot type and file; the launch state; "
                    "the predicted impact; the measured position and model error where they "
                    "exist; status, reasons and the model options. Columns: docs/export.md. "
                    "--session and --player together export that player's shots of that session.")
    p.add_argument("--session", type=int, metavar="ID", help="the shots of this session")
    p.add_argument("--player", metavar="NAME", help="the shots of this player")
    p.add_argument("--all", action="store_true", help="every stored shot")
    p.add_argument("--format", required=True, choices=["csv", "parquet", "json"],
                   help="parquet needs pyarrow (pip install 'puckapp[parquet]')")
    p.add_argument("--out", required=True, metavar="FILE", help="the file to write (replaced)")
    p.add_argument("--excel", action="store_true",
                   help="CSV for Excel: UTF-8 with a byte-order mark (accented names read right)")
    add_data_argument(p)
    p.add_argument("--json", action="store_true", help="print a JSON summary line")
    p.set_defaults(func=run_export)


@store_errors
def run_export(args: argparse.Namespace) -> int:
    from puckapp.report.export import shots_frame, write_export

    if args.all and (args.session is not None or args.player is not None):
        raise PuckappError("--all exports every shot: give it alone, not with --session or --player")
    if not args.all and args.session is None and args.player is None:
        raise PuckappError("choose what to export: --session ID, --player NAME or --all")
    if args.excel and args.format != "csv":
        raise PuckappError(f"--excel is for CSV: give --format csv, not {args.format}")
    with open_store_from_args(args, create=False) as store:
        df = shots_frame(store, session_id=args.session, player=args.player)
    path = write_export(df, args.out, args.format, excel=args.excel)
    counts = df["status"].value_counts().to_dict()
    summary = {"out": str(path), "format": args.format, "rows": int(len(df)),
               "status": {k: int(v) for k, v in sorted(counts.items())}}
    if args.json:
        print(jsontext.dumps(summary))
    else:
        detail = ", ".join(f"{v} {k}" for k, v in summary["status"].items())
        print(f"exported {len(df)} shot(s){f' ({detail})' if detail else ''} to {path} ({args.format})")
    return 0
