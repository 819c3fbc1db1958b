"""`puckapp report`: a player's PDF accuracy report (player or staff), a session's summary of every
player on it (--summary), or just their metrics."""

from __future__ import annotations

import argparse
import sys

from puckapp import jsontext
from puckapp.cli.store_cmds import add_data_argument, open_store_from_args, store_errors
from puckapp.errors import PuckappError


def register(sub) -> None:
    q = sub.add_parser(
        "report", help="write a player's PDF accuracy report (player or --staff), or a session's --summary",
        description="Write the Shot Accuracy Report of a player for one session, the sessions of a "
                    "date range that the player shot in, or (default) all of the player's sessions; "
                    "study averages and the handedness test pool every player of exactly those "
                    "sessions. Page 1 of the player report says what to work on, gives the headline "
                    "in plain words (with the position accuracy and a tested 'since last time') and "
                    "the target faces with each shot type's 1 and 2 sigma ellipse; then the tables, "
                    "Table 2's launch figures, speed against accuracy, progress and the shots one by "
                    "one. --staff adds the staff pages (shots left out and why, model validation, "
                    "Bland-Altman, Fig. 6). Default file: reports/<name>_p<id>_<sessions>"
                    "[_staff].pdf. --session ID --summary instead writes the session summary, a "
                    "staff report of every player on the session (a table of players, the pooled "
                    "faces and tables, exclusions, validation): reports/Session_s<id>_<date>_summary.pdf. "
                    "An existing file is replaced only by the same report.")
    q.add_argument("--player", metavar="NAME", help="the player (required unless --summary)")
    q.add_argument("--session", type=int, metavar="ID", help="the one session to report")
    q.add_argument("--from", dest="date_from", metavar="YYYY-MM-DD", help="first session date")
    q.add_argument("--to", dest="date_to", metavar="YYYY-MM-DD", help="last session date")
    q.add_argument("--staff", action="store_true",
                   help="the staff report: the player's pages plus validation and study pages")
    q.add_argument("--summary", action="store_true",
                   help="with --session: the session summary of every player on it (a staff report)")
    q.add_argument("--out", metavar="FILE.pdf|DIR/", help="PDF path, or a folder for the default name")
    q.add_argument("--page-size", choices=["A4", "letter"], default="A4")
    q.add_argument("--no-pdf", action="store_true", help="print the metrics only")
    add_data_argument(q)
    q.add_argument("--json", action="store_true", help="print the metrics as JSON")
    q.set_defaults(func=run_report)


@store_errors
def run_report(args: argparse.Namespace) -> int:
    from puckapp.report.build import write_player_report

    if args.session is not None and (args.date_from or args.date_to):
        raise PuckappError("give --session or --from/--to, not both")
    if args.summary:
        return _run_summary(args)
    if not args.player:
        raise PuckappError("give --player NAME (or --session ID --summary for every player of a session)")
    with open_store_from_args(args, create=False) as store:
        res = write_player_report(store, args.player, args.session, args.out, date_from=args.date_from,
                                  date_to=args.date_to, write_pdf=not args.no_pdf,
                                  page_size=args.page_size, staff=args.staff)
    if args.json:
        from puckapp.report.figures import pool_json

        extra = dict(res.figures)
        if res.staff and res.pool is not None:
            extra["pool"] = pool_json(res.pool, res.study_points)
        print(jsontext.dumps({"player": args.player, "session": args.session, "n_shots": res.n_shots,
                          "pdf": str(res.path) if res.path else None,
                          "cells": [c.to_json() for c in res.cells],
                          "staff": res.staff, "replaced": res.replaced,
                          "n_excluded": res.n_excluded, "message": res.message or None,
                          "excluded": [{"file": e.file, "date": e.date, "shot_type": e.shot_type,
                                        "target": e.target, "status": e.status, "shot_id": e.shot_id,
                                        "reasons": list(e.reasons)} for e in res.excluded],
                          **extra}))
        return 0
    if res.path:
        kind = "staff report" if res.staff else "report"
        verb = "replaced (same report, regenerated)" if res.replaced else "written to"
        print(f"{kind} {verb}: {res.path}" if res.replaced else f"{kind} {verb} {res.path}")
    if res.message:
        sys.stdout.write(f"note: {res.message}\n")
    elif res.n_excluded:
        print(f"  {res.n_shots} analysed shot(s); {res.n_excluded} not analysed "
              "(listed with their reasons in the staff report)")
    for c in res.cells:
        print(f"  {c.shot_type:5s} {c.target:6s} n={c.n:3d}  L-R {number_text(c.mean_lr_cm, 1, 6, True)} cm  "
              f"vertical {number_text(c.mean_vertical_cm, 1, 6, True)} cm  radial {number_text(c.mean_radial_cm, 1, 5)} cm  "
              f"grouping {number_text(c.grouping_cm, 1, 5)} cm  speed {number_text(c.mean_speed_mps, 1, 4)} m/s  "
              f"on target {number_text(c.on_target_pct, 0, 3)} %")
    return 0


def _run_summary(args: argparse.Namespace) -> int:
    """report --session ID --summary: the session's staff summary of every player on it."""
    import dataclasses

    from puckapp.report.build import write_session_report

    if args.session is None or args.date_from or args.date_to:
        raise PuckappError("--summary covers one session: give --session ID")
    if args.player:
        raise PuckappError("--summary covers every player of the session: leave out --player "
                           "(or leave out --summary for that player's report)")
    with open_store_from_args(args, create=False) as store:
        res = write_session_report(store, args.session, args.out, page_size=args.page_size,
                                   write_pdf=not args.no_pdf)
    if args.json:
        def num(v):
            return v if not isinstance(v, float) or v == v else None
        print(jsontext.dumps({"session": args.session, "pdf": str(res.path) if res.path else None,
                          "n_shots": res.n_shots, "n_excluded": res.n_excluded, "replaced": res.replaced,
                          "players": [{k: num(v) for k, v in dataclasses.asdict(r).items()} for r in res.rows]}))
        return 0
    if res.path:
        print(f"session summary {'replaced (same report, regenerated):' if res.replaced else 'written to'} "
              f"{res.path}")
    print(f"  {res.n_shots} analysed shot(s) of {len(res.rows)} player(s)"
          + (f"; {res.n_excluded} not analysed (listed in the PDF)" if res.n_excluded else ""))
    from puckapp.display import printable

    for r in res.rows:
        print(printable(f"  {r.name[:24]:24s} n={r.n_ok:3d}  on target {number_text(r.on_target_pct, 0, 3)} %  "
                        f"mean r {number_text(r.mean_radial_cm, 1, 5)} cm  RMS r {number_text(r.rms_radial_cm, 1, 5)} cm"
                        f"  SD x {number_text(r.sd_lr_cm, 1, 5)}  z {number_text(r.sd_vertical_cm, 1, 5)} cm"))
    return 0


def number_text(v: float, nd: int, width: int, sign: bool = False) -> str:
    """A number as the report shows it (halves rounded up), ASCII minus, right-aligned."""
    from puckapp.report.text import fmt

    return fmt(v, nd, sign=sign).replace("\u2212", "-").replace("\u2013", "-").rjust(width)
