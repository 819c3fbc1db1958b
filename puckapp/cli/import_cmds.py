"""`puckapp import` and `puckapp rerun`: shots in, results re-run (`report` is in report_cmd)."""

from __future__ import annotations

import argparse

from puckapp import jsontext
from puckapp.capture import formats as capture_formats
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
    p.add_argument("--format", default="auto", choices=["auto", *capture_formats.names()])
    p.add_argument("--max-file-mb", type=float, default=256.0, metavar="MB",
                   help="refuse capture files larger than this, MiB (default 256)")
    _model_args(p)
    add_data_argument(p)
    p.add_argument("--json", action="store_true", help="one JSON object per file, one per line")
    p.set_defaults(func=run_import)

    r = sub.add_parser("rerun", help="re-fly stored shots with other model options (no re-import)",
                       description="Re-fly the stored launch states of the analysed shots to their targets "
                                   "with a model, and store the new predictions (no re-import). With no "
                                   "model option, each shot gets its session's model (its profile, else "
                                   "the default model); --profile NAME uses that profile's parameters, "
                                   "the other flight-model options build one by hand.")
    r.add_argument("--session", type=int, metavar="ID", help="only this session's shots")
    _model_args(r)
    add_data_argument(r)
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=run_rerun)


def _model_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("flight model (default: the session's model profile, else the default model)")
    g.add_argument("--profile", metavar="NAME",
                   help="a model profile (puckapp calibrate); 'default' for the default model")
    g.add_argument("--no-aero", action="store_true", help="gravity only")
    g.add_argument("--magnus", action="store_true", help="add the Magnus side force")
    g.add_argument("--scale", type=scales, default={}, metavar="CL=1.1,CD=0.9,CM=1.0")
    g.add_argument("--coefficients", metavar="FILE.csv", help="coefficient table CSV")


def _explicit(args) -> bool:
    return bool(args.no_aero or args.magnus or args.scale or args.coefficients)


def _options(args, store=None):
    """The ModelOptions the flags ask for; None (each session's model) when none is given.
    --profile needs the store; it cannot be combined with the other model flags."""
    from puckapp.errors import PuckappError
    from puckapp.physics import load_table_csv
    from puckapp.store.importer import ModelOptions

    if args.profile is not None:
        if _explicit(args):
            raise PuckappError("give --profile NAME or the model options (--no-aero, --magnus, --scale, "
                               "--coefficients), not both: a profile is a complete model")
        from puckapp.store.profiles import resolve_profile

        profile = resolve_profile(store, args.profile)
        return profile.model_options() if profile is not None else ModelOptions()
    if not _explicit(args):
        return None
    if args.coefficients:
        load_table_csv(args.coefficients)  # validate now, with a clear error
    from puckapp.physics.params import scale_values

    return ModelOptions(aero=not args.no_aero, magnus=args.magnus, **scale_values(args.scale),
                        coefficients_csv=args.coefficients)


def _max_bytes(mb: float) -> int:
    from puckapp.errors import PuckappError

    if not (mb == mb and 0 < mb < 2**40):
        raise PuckappError(f"--max-file-mb must be a positive number of MiB, got {mb:g}")
    return int(mb * 2**20)


@store_errors
def run_import(args: argparse.Namespace) -> int:
    import sys

    from puckapp.display import printable
    from puckapp.store.importer import import_captures

    from puckapp.store import get_session
    from puckapp.store.importer import session_model

    max_bytes = _max_bytes(args.max_file_mb)
    with open_store_from_args(args) as store:
        options = _options(args, store)
        session = get_session(store, args.session)
        model = (options or session_model(store, session)).label()
        whose = " (the session's)" if options is None else ""

        def emit(_i: int, _n: int, o) -> None:
            """Each file's line as soon as its shot is committed (a killed batch still told the caller)."""
            if args.json:
                print(jsontext.dumps(o.to_json()), flush=True)
            elif o.status != "error":
                msg = str(o.message).removeprefix(f"{o.status}: ")   # the status is said once
                print(printable(f"{o.file}: shot {o.shot_id} {o.status}: {msg}"), flush=True)
            if o.status == "error":
                sys.stderr.write(f"puckapp: error: {printable(o.message)}\n")
                sys.stderr.flush()

        outcomes = import_captures(store, args.captures, session_id=session.id, player=args.player,
                                   shot_type=args.shot_type, target=args.target, fmt=args.format,
                                   model_options=options, max_bytes=max_bytes, progress=emit)
    if not args.json:
        n_ok = sum(o.status == "ok" for o in outcomes)
        n_ex = sum(o.status == "excluded" for o in outcomes)
        n_err = sum(o.status == "error" for o in outcomes)
        print(printable(f"{len(outcomes)} file(s): {n_ok} ok, {n_ex} excluded, {n_err} not imported; "
                        f"{model}{whose}"))
    return 2 if any(o.status == "error" for o in outcomes) else 0


@store_errors
def run_rerun(args: argparse.Namespace) -> int:
    import sys

    from puckapp.display import printable
    from puckapp.store import get_session, list_sessions
    from puckapp.store.importer import rerun_model

    with open_store_from_args(args) as store:
        options = _options(args, store)
        sessions = [get_session(store, args.session)] if args.session is not None else list_sessions(store)
        n = rerun_model(store, options, session_id=args.session)
    if options is None:
        label = "each session's model (its profile, else the default model)"
    else:
        label = options.label()
        other = [s for s in sessions if s.n_shots and (s.profile or None) != options.profile]
        if other and not args.json:
            ids = ", ".join(str(s.id) for s in other)
            sys.stderr.write(printable(f"puckapp: note: session(s) {ids} keep their own model for new imports "
                                       "and watch mode (set it with: puckapp session edit ID --profile NAME)")
                             + "\n")
    if args.json:
        print(jsontext.dumps({"updated": n, "model": label,
                          "profile": options.profile if options is not None else None}))
    else:
        print(printable(f"re-ran the model on {n} shot(s) with {label}"))
    return 0
