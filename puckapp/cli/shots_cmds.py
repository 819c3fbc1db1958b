"""`puckapp import` and `puckapp rerun`: shots in, results re-run (`report` is in report_cmd)."""

from __future__ import annotations

import argparse
import json

from puckapp.cli.common import scales
from puckapp.cli.store_cmds import add_data_argument, open_store_from_args, store_errors


def register(sub) -> None:
    p = sub.add_parser("import", help="analyse captures and store them as shots of a session",
                       description="Analyse each capture (launch extraction + flight to the session's "
                                   "target) and store it. A file that cannot be read is reported and "
                                   "not stored; the others still land. Folders are expanded.")
    p.add_argument("captures", nargs="+", metavar="CAPTURE", help="capture files or folders")
    p.add_argument("--session", type=int, required=True, metavar="ID")
    p.add_argument("--player", required=True, metavar="NAME")
    p.add_argument("--shot-type", required=True, choices=["wrist", "slap"])
    p.add_argument("--target", required=True, metavar="NAME", help="a target of the session")
    p.add_argument("--format", default="auto", choices=["auto", "vicon-csv", "c3d", "qtm-tsv"])
    _model_args(p)
    add_data_argument(p)
    p.add_argument("--json", action="store_true", help="one JSON object per file, one per line")
    p.set_defaults(func=run_import)

    r = sub.add_parser("rerun", help="re-fly stored shots with other model options (no re-import)")
    r.add_argument("--session", type=int, metavar="ID", help="only this session's shots")
    _model_args(r)
    add_data_argument(r)
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=run_rerun)


def _model_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("flight model")
    g.add_argument("--no-aero", action="store_true", help="gravity only")
    g.add_argument("--magnus", action="store_true", help="add the Magnus side force")
    g.add_argument("--scale", type=scales, default={}, metavar="CL=1.1,CD=0.9,CM=1.0")
    g.add_argument("--coefficients", metavar="FILE.csv", help="coefficient table CSV")


def _options(args):
    from puckapp.physics import load_table_csv
    from puckapp.store.importer import ModelOptions

    if args.coefficients:
        load_table_csv(args.coefficients)  # validate now, with a clear error
    return ModelOptions(aero=not args.no_aero, magnus=args.magnus, cl_scale=args.scale.get("CL", 1.0),
                        cd_scale=args.scale.get("CD", 1.0), cm_scale=args.scale.get("CM", 1.0),
                        coefficients_csv=args.coefficients)


@store_errors
def run_import(args: argparse.Namespace) -> int:
    import sys

    from puckapp.store.importer import import_captures

    with open_store_from_args(args) as store:
        outcomes = import_captures(store, args.captures, session_id=args.session, player=args.player,
                                   shot_type=args.shot_type, target=args.target, fmt=args.format,
                                   model_options=_options(args))
    for o in outcomes:
        if args.json:
            print(json.dumps(o.to_json()))
        elif o.status == "error":
            pass
        else:
            print(f"{o.file}: shot {o.shot_id} {o.status}: {o.message}")
        if o.status == "error":
            sys.stderr.write(f"puckapp: error: {o.message}\n")
    if not args.json:
        n_ok = sum(o.status == "ok" for o in outcomes)
        n_ex = sum(o.status == "excluded" for o in outcomes)
        n_err = sum(o.status == "error" for o in outcomes)
        print(f"{len(outcomes)} file(s): {n_ok} ok, {n_ex} excluded, {n_err} not imported")
    return 2 if any(o.status == "error" for o in outcomes) else 0


@store_errors
def run_rerun(args: argparse.Namespace) -> int:
    from puckapp.store.importer import rerun_model

    with open_store_from_args(args) as store:
        n = rerun_model(store, _options(args), session_id=args.session)
    print(json.dumps({"updated": n}) if args.json else f"re-ran the model on {n} shot(s)")
    return 0
