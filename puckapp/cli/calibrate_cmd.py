"""`puckapp calibrate`, `puckapp profile ...`, `puckapp validate` and `puckapp study ...`.

Calibrate the flight model to a facility's validation shots (stored with measured positions), keep
the result as a named model profile, check a session's model errors (thesis Tables 3-4), and make a
synthetic validation study to try it all on.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from puckapp.capture.formats import short_names
from puckapp import jsontext
from puckapp.cli.common import finite, non_negative, whole_at_least
from puckapp.cli.store_cmds import add_data_argument, open_store_from_args, store_errors
from puckapp.errors import PuckappError


def _print_json(value) -> None:
    sys.stdout.write(jsontext.dumps(_clean(value)) + "\n")


def _clean(value):
    """NaN/inf -> None so the output is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def _fit_list(text: str) -> tuple[str, ...]:
    from puckapp.analysis.profile_fit import FIT_NAMES, _parse_fit

    try:
        return _parse_fit(text)
    except PuckappError:
        raise argparse.ArgumentTypeError(f"expected a comma list of {','.join(FIT_NAMES)}, got {text!r}") from None


# -------------------------------------------------------------------------------------- calibrate

@store_errors
def run_calibrate(args: argparse.Namespace) -> int:
    from puckapp.store import get_session
    from puckapp.store.profiles import calibrate_profile, calibration_shots, check_profile_name, stored_name

    check_profile_name(args.name)
    with open_store_from_args(args, create=False) as store:  # read-only until there is a result
        existing = stored_name(store, args.name) if not store.ephemeral else None
        if existing is not None and not args.replace:
            raise PuckappError(f"a model profile named '{existing}' already exists (choose another "
                               f"--name, or --replace it)")
        for sid in args.session:
            get_session(store, sid)
        shots, skipped = calibration_shots(store, args.session)
    if not args.json:
        sys.stderr.write(f"calibrating on {len(shots)} shot(s) with a measured position from session(s) "
                         f"{', '.join(map(str, dict.fromkeys(args.session)))}"
                         f" ({len(skipped)} left out); fitting {','.join(args.fit)} ...\n")
        sys.stderr.flush()
    with open_store_from_args(args) as store:
        outcome = calibrate_profile(store, args.session, args.name, fit=args.fit, notes=args.notes or "",
                                    replace=args.replace)
    profile, fit, rerun = outcome.profile, outcome.fit, outcome.reanalysed
    if args.json:
        _print_json({**fit, "profile_id": profile.id, "created_at": profile.created_at,
                     "sessions": list(profile.session_ids),
                     "reanalysed": {str(k): v for k, v in rerun.items()}})
        return 0
    from puckapp.display import printable

    for line in describe_fit(profile.name, fit, profile.session_ids, profile.created_at).splitlines():
        print(printable(line))
    if rerun:
        print(f"  re-analysed {sum(rerun.values())} shot(s) of session(s) {', '.join(map(str, rerun))}, "
              "which use this profile")
    else:
        print(printable(f"  use it: puckapp session edit ID --profile {_quoted(profile.name)}   (or rerun "
                        "--profile, fmu build --profile)"))
    return 0


def _quoted(name: str) -> str:
    import shlex

    return shlex.quote(name)


def _interval(ci) -> str:
    return "(not fitted)" if ci is None else f"[{ci[0]:.3f}, {ci[1]:.3f}]"


def describe_fit(name: str, fit: dict, sessions, created: str) -> str:
    """The readable form of a profile's calibration."""
    p, ci = fit["parameters"], fit["ci95"]
    lines = [f"model profile '{name}' ({created}), fitted on {fit['n_shots']} shots of session(s) "
             f"{', '.join(map(str, sessions))}",
             "  parameter      value   95 % interval"]
    from puckapp.physics.params import FITTABLE

    for key, label in ((q.name, q.label) for q in FITTABLE):
        val = p[key]
        lines.append(f"  {label:<12} {val:7.3f}   {_interval(ci.get(key))}")
    lines.append(f"  Magnus force   {'on' if p['magnus'] else 'off'}")
    b, a = fit.get("before", {}), fit.get("after", {})
    lines.append(f"  mean absolute error  before {fit['mae_before_cm']:.2f} cm, after {fit['mae_after_cm']:.2f} cm, "
                 f"5-fold cross-validated {fit['cv_mae_cm']:.2f} cm")
    if b and a:
        bl, br = b["bias_x_cm"], a["bias_x_cm"]
        lines.append(f"  lateral bias (model - measured)  left-handed {_cm(bl.get('L'))} -> {_cm(br.get('L'))}, "
                     f"right-handed {_cm(bl.get('R'))} -> {_cm(br.get('R'))}")
    if fit.get("excluded"):
        lines.append(f"  left out: {len(fit['excluded'])} shot(s) whose model flight stops before the plane")
    return "\n".join(lines)


def _cm(v) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:+.2f} cm"


# ---------------------------------------------------------------------------------------- profile

@store_errors
def run_profile_list(args: argparse.Namespace) -> int:
    from puckapp.display import printable
    from puckapp.store.profiles import list_profiles, sessions_using

    with open_store_from_args(args, create=False) as store:
        profiles = list_profiles(store)
        used = {p.id: sessions_using(store, p.id) for p in profiles}
    if args.json:
        _print_json([{**p.to_dict(), "used_by": used[p.id]} for p in profiles])
        return 0
    if not profiles:
        print("no model profiles yet (make one with: puckapp calibrate --session ID --name NAME)")
        return 0
    width = max(4, *(len(printable(p.name)) for p in profiles))
    print(f"{'NAME':<{width}}  CREATED                    SHOTS  SESSIONS  C_L    C_D    C_M    MAGNUS k  MAE cm"
          "  MODEL OF")
    for p in profiles:
        q = p.parameters
        k = f"{q['magnus_k']:.3f}" if q["magnus"] else "off"
        mae = p.fit.get("mae_after_cm")
        print(f"{printable(p.name):<{width}}  {p.created_at:<25}  {p.n_shots:>5}  "
              f"{','.join(map(str, p.session_ids)):<8}  "
              f"{q['cl_scale']:.3f}  {q['cd_scale']:.3f}  {q['cm_scale']:.3f}  {k:<8}  "
              f"{'-' if mae is None else f'{mae:.2f}':>6}  "
              + (("session " + ",".join(map(str, used[p.id]))) if used[p.id] else "-"))
    return 0


@store_errors
def run_profile_show(args: argparse.Namespace) -> int:
    from puckapp.display import printable
    from puckapp.store.profiles import get_profile, sessions_using

    with open_store_from_args(args, create=False) as store:
        profile = get_profile(store, args.name)
        used = sessions_using(store, profile.id)
    if args.json:
        _print_json({**profile.to_dict(), "used_by": used})
        return 0
    if profile.fit.get("parameters"):
        for line in describe_fit(profile.name, profile.fit, profile.session_ids, profile.created_at).splitlines():
            print(printable(line))
    else:
        print(printable(f"model profile {profile.summary()}"))
    print("  the model of session(s) " + ", ".join(map(str, used)) if used
          else "  not the model of any session (set it with: puckapp session edit ID --profile NAME)")
    if profile.notes:
        print(printable(f"  notes: {profile.notes}"))
    return 0


@store_errors
def run_profile_delete(args: argparse.Namespace) -> int:
    from puckapp.display import printable
    from puckapp.store.profiles import delete_profile

    with open_store_from_args(args) as store:
        profile = delete_profile(store, args.name)
    if args.json:
        _print_json({"deleted": profile.name, "id": profile.id})
    else:
        print(printable(f"deleted model profile '{profile.name}' (shots keep the results they were computed "
                        "with, and their model options still name it)"))
    return 0


# --------------------------------------------------------------------------------------- validate

def validation_json(points) -> dict:
    """Thesis Tables 3-4 over the measured shots: the contract keys and the per-condition detail."""
    from puckapp.analysis.validation import validate

    v = validate(points)
    cm = 100.0

    def c(x):
        return None if x is None or not math.isfinite(x) else x * cm

    hx = next((h for h in v.handedness if h.axis == "x"), None)
    hz = next((h for h in v.handedness if h.axis == "z"), None)
    return {
        "n": v.n,
        "mae_x_cm": c(v.mae_all.mae_x_m), "mae_z_cm": c(v.mae_all.mae_z_m),
        "mae_total_cm": c(v.mae_all.mae_total_m),
        "bias_x_cm": {"L": c(hx.mean_left_m) if hx and hx.n_left else None,
                      "R": c(hx.mean_right_m) if hx and hx.n_right else None},
        "bias_z_cm": {"L": c(hz.mean_left_m) if hz and hz.n_left else None,
                      "R": c(hz.mean_right_m) if hz and hz.n_right else None},
        "n_by_hand": {"L": hx.n_left if hx else 0, "R": hx.n_right if hx else 0},
        "handedness_x": {"t": hx.t if hx else None, "df": hx.df if hx else None, "p": hx.p if hx else None,
                         "method": getattr(hx, "method", None) if hx else None},
        "table3": [{"shot_type": m.shot_type, "target": m.target, "n": m.n, "mae_x_cm": c(m.mae_x_m),
                    "mae_z_cm": c(m.mae_z_m), "mae_total_cm": c(m.mae_total_m)} for m in v.mae],
        "table4": [{"target": b.label, "axis": b.axis, "n": b.n, "mean_cm": c(b.bias_m),
                    "upper_95_cm": c(b.loa_upper_m), "lower_95_cm": c(b.loa_lower_m)}
                   for b in v.bland_altman],
    }


@store_errors
def run_validate(args: argparse.Namespace) -> int:
    from puckapp.display import printable
    from puckapp.report.build import shot_points
    from puckapp.store import get_session, list_shots

    with open_store_from_args(args, create=False) as store:
        session = get_session(store, args.session)
        points = shot_points(store, player=args.player, session_ids=[session.id])
        shots = [s for s in list_shots(store, session.id) if s.status == "ok"]
        profiles = sorted({(s.model_options or {}).get("profile") or "default" for s in shots})
        from puckapp.report.build import model_text

        model_line = model_text(shots)
    measured = [p for p in points if p.has_measurement]
    if not measured:
        who = f" of {args.player}" if args.player else ""
        raise PuckappError(f"session {session.id} has no analysed shots{who} with a measured position at "
                           f"the target plane: nothing to validate")
    out = {**validation_json(measured), "session": session.id, "player": args.player,
           "models": profiles, "profile": session.profile, "model": model_line}
    if args.json:
        _print_json(out)
        return 0
    print(printable(f"model validation, session {session.id} ({session.date})"
                    + (f", {args.player}" if args.player else "")
                    + f": {out['n']} shots with a measured position; model: {', '.join(profiles)}"))
    print(printable(f"  model of the stored predictions: {model_line}"))
    if [session.profile or "default"] != profiles:
        own = f"profile '{session.profile}'" if session.profile else "the default model"
        print(printable(f"  note: the session's model is {own}; re-run its shots with it: "
                        f"puckapp rerun --session {session.id}"))
    print(f"  mean absolute error  x {out['mae_x_cm']:.2f} cm  z {out['mae_z_cm']:.2f} cm  "
          f"total {out['mae_total_cm']:.2f} cm")
    print(f"  lateral bias (model - measured)  left-handed {_cm(out['bias_x_cm']['L'])}  "
          f"right-handed {_cm(out['bias_x_cm']['R'])}")
    print("  Table 3   shot type  target    n   MAE x    MAE z    total")
    for row in out["table3"]:
        print(f"            {row['shot_type']:<9}  {row['target']:<6}  {row['n']:>3}  {row['mae_x_cm']:5.2f} cm"
              f"  {row['mae_z_cm']:5.2f} cm  {row['mae_total_cm']:5.2f} cm")
    print("  Table 4   target  axis    n    mean     95 % limits of agreement")
    for row in out["table4"]:
        lo, hi = row["lower_95_cm"], row["upper_95_cm"]
        print(f"            {row['target']:<6}  {row['axis']:<4}  {row['n']:>3}  {_cm(row['mean_cm']):>9}  "
              + ("-" if lo is None else f"{lo:+.2f} .. {hi:+.2f} cm"))
    return 0


# ------------------------------------------------------------------------------------------ study

def run_study_make(args: argparse.Namespace) -> int:
    from puckapp.capture.study import StudySpec, make_study
    from puckapp.capture.truth import TruthModel

    truth = TruthModel(lift_factor=args.truth_lift, drag_factor=args.truth_drag,
                       pitch_factor=args.truth_pitch, magnus_k=args.truth_magnus)
    spec = StudySpec(seed=args.seed, n_sessions=args.sessions, truth=truth, noise_mm=args.noise_mm,
                     fmt=args.format)
    if not args.json:
        sys.stderr.write(f"making a {args.sessions}-session validation study in {args.dir} ...\n")
    res = make_study(args.dir, spec)
    m = res.manifest
    if args.json:
        _print_json({"folder": str(res.folder), "n_shots": res.n_shots,
                     "sessions": [{"name": s["name"], "date": s["date"], "n_shots": len(s["shots"])}
                                  for s in m["sessions"]],
                     "equivalent_parameters": m["equivalent_parameters"], "truth": m["truth"]})
        return 0
    eq = m["equivalent_parameters"]
    print(f"wrote {res.n_shots} captures ({len(m['sessions'])} sessions, {len(m['players'])} players) to "
          f"{res.folder}")
    print(f"  truth: not puckapp's model; it equals puckapp's with C_L x{eq['cl_scale']:.3f}, "
          f"C_D x{eq['cd_scale']:.3f}, C_M x{eq['cm_scale']:.3f} and Magnus k {eq['magnus_k']:.3f} "
          f"(first-order equivalents along these flights)")
    print(f"  load it: puckapp study load {res.folder}   (or run {res.folder / 'commands.sh'}, "
          f"which uses puckapp import)")
    return 0


@store_errors
def run_study_load(args: argparse.Namespace) -> int:
    from puckapp.capture.study import groups, read_manifest
    from puckapp.physics import air_density
    from puckapp.store import TargetSpec, add_player, create_session, find_player
    from puckapp.store.importer import import_captures

    folder = Path(args.dir)
    m = read_manifest(folder)
    out = {"sessions": [], "outcomes": {"ok": 0, "excluded": 0, "error": 0}}
    with open_store_from_args(args) as store:
        for p in m["players"]:
            found = find_player(store, p["name"])
            if found is None:
                add_player(store, p["name"], p["hand"])
            elif found.hand != p["hand"]:
                raise PuckappError(f"player '{found.name}' is stored as {found.hand}-handed but the study "
                                   f"has {p['hand']}")
        targets = [TargetSpec(t["name"], tuple(t["offset"]), t.get("diameter", 0.327), t.get("height", 0.76))
                   for t in m["targets"]]
        for s in m["sessions"]:
            session = create_session(store, date=s["date"], facility=m.get("facility", ""),
                                     temperature_c=s.get("temperature"), humidity_pct=s.get("humidity"),
                                     pressure_pa=s.get("pressure"), density_fn=air_density,
                                     reference_marker=m["reference_marker"], targets=targets,
                                     notes=f"study {folder.name} session {s['name']}")
            errors = []
            for (player, kind, target), sub in groups(m, s).items():
                for o in import_captures(store, [folder / sub], session_id=session.id, player=player,
                                         shot_type=kind, target=target):
                    out["outcomes"][o.status] += 1
                    if o.status == "error":
                        errors.append(o.message)
            out["sessions"].append({"name": s["name"], "id": session.id, "date": s["date"],
                                    "n_shots": len(s["shots"]), "errors": errors})
    if args.json:
        _print_json(out)
        return 0
    n = out["outcomes"]
    print(f"loaded {sum(n.values())} captures: {n['ok']} ok, {n['excluded']} excluded, {n['error']} not imported")
    for s in out["sessions"]:
        print(f"  study session {s['name']} -> puckapp session {s['id']} ({s['date']}, {s['n_shots']} shots)")
    if len(out["sessions"]) >= 2:
        a, b = out["sessions"][0]["id"], out["sessions"][1]["id"]
        print(f"next: puckapp validate --session {b}; puckapp calibrate --session {a} --name study")
    return 2 if n["error"] else 0


# --------------------------------------------------------------------------------------- register

def register(sub) -> None:
    from puckapp.analysis.profile_fit import DEFAULT_FIT

    p = sub.add_parser(
        "calibrate", help="fit the model to validation shots and store it as a model profile",
        description="Fit coefficient scales (C_L, C_D, C_M) and the Magnus k to the model error E - M of "
                    "the sessions' shots that have a measured position, by robust bounded least squares "
                    "over the batch integrator; report MAE before and after, a 5-fold cross-validated "
                    "MAE and a 95 % interval per parameter, and store the result as a named model "
                    "profile. Refused (exit 2, nothing stored) with fewer than 10 usable shots, for a "
                    "parameter the shots cannot identify (Magnus from one hand only, C_D from one "
                    "distance, an ill-conditioned fit) and when the fit does not converge.")
    p.add_argument("--session", type=int, action="append", required=True, metavar="ID",
                   help="a session with validation shots (repeatable)")
    p.add_argument("--name", required=True, metavar="NAME", help="name of the model profile to store")
    p.add_argument("--fit", type=_fit_list, default=DEFAULT_FIT, metavar="cl,cd,cm,magnus",
                   help=f"parameters to fit (default {','.join(DEFAULT_FIT)}; C_M is rarely identifiable)")
    p.add_argument("--replace", action="store_true", help="replace an existing profile of that name")
    p.add_argument("--notes", metavar="TEXT", help="a note stored with the profile")
    add_data_argument(p)
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=run_calibrate)

    prof = sub.add_parser("profile", help="list, show or delete model profiles",
                          description="Model profiles are the calibrations `puckapp calibrate` stores.")
    psub = prof.add_subparsers(dest="profile_command", metavar="ACTION")
    prof.set_defaults(func=lambda args: (prof.print_help(), 0)[1])
    for name, help_text, func in (("list", "list model profiles", run_profile_list),
                                  ("show", "show one profile with its fit statistics", run_profile_show),
                                  ("delete", "delete a profile", run_profile_delete)):
        q = psub.add_parser(name, help=help_text, description=help_text)
        if name != "list":
            q.add_argument("name", metavar="NAME")
        add_data_argument(q)
        q.add_argument("--json", action="store_true", help="print JSON instead of text")
        q.set_defaults(func=func)

    v = sub.add_parser(
        "validate", help="model error of a session's stored predictions (thesis Tables 3-4)",
        description="Compare the stored model predictions E of a session with the measured positions M "
                    "at the target plane: mean absolute error in x, z and total (Table 3, per shot "
                    "type and target), Bland-Altman bias and limits (Table 4), and the lateral bias "
                    "of left- and right-handed shooters.")
    v.add_argument("--session", type=int, required=True, metavar="ID")
    v.add_argument("--player", metavar="NAME", help="only this player's shots")
    add_data_argument(v)
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.set_defaults(func=run_validate)

    st = sub.add_parser("study", help="make or load a synthetic validation study",
                        description="A synthetic validation study: sessions of left- and right-handed "
                                    "players shooting at a near (6 m) and a far (10 m) target, captured "
                                    "around release and again around the target plane (so the capture "
                                    "measures where the puck went), flown by an independent 6-DOF truth "
                                    "that is not puckapp's model.")
    ssub = st.add_subparsers(dest="study_command", metavar="ACTION")
    st.set_defaults(func=lambda args: (st.print_help(), 0)[1])
    mk = ssub.add_parser("make", help="write a study's captures, study.json and commands.sh",
                         description="Write a study folder: captures per session/player/shot type/target, "
                                     "study.json (setup, truth, each shot's true impact) and commands.sh "
                                     "(the puckapp player/session/import commands that load it).")
    mk.add_argument("dir", metavar="DIR", help="a new or empty folder")
    mk.add_argument("--seed", type=int, default=2026, help="random seed (default 2026)")
    mk.add_argument("--sessions", type=whole_at_least(1, "need at least one session"), default=2,
                    metavar="N", help="number of sessions (default 2)")
    mk.add_argument("--format", choices=[*short_names(), "mixed"], default="csv",
                    help="capture format: Vicon CSV, C3D, QTM TSV or a mix (default csv)")
    mk.add_argument("--noise-mm", type=non_negative, default=0.5, metavar="MM",
                    help="marker noise SD, mm (default 0.5; each shot varies +/-30 %%)")
    g = mk.add_argument_group("truth (factors on the truth's own analytic coefficient shapes, which at 1 "
                              "are close to puckapp's default table)")
    g.add_argument("--truth-lift", type=non_negative, default=1.25, metavar="F", help="lift factor (1.25)")
    g.add_argument("--truth-drag", type=finite, default=1.10, metavar="F", help="drag factor (1.10)")
    g.add_argument("--truth-pitch", type=non_negative, default=0.90, metavar="F",
                   help="pitch-moment factor (0.90)")
    g.add_argument("--truth-magnus", type=non_negative, default=0.18, metavar="K",
                   help="Magnus coefficient of the truth's C_Y = k r w / V (0.18)")
    mk.add_argument("--json", action="store_true", help="print a JSON summary")
    mk.set_defaults(func=run_study_make)
    ld = ssub.add_parser("load", help="create the study's players and sessions and import its captures",
                         description="Create the study's players (or reuse them) and one puckapp session "
                                     "per study session, and import every capture with the ordinary "
                                     "import path, so measured positions are stored.")
    ld.add_argument("dir", metavar="DIR", help="a folder made by puckapp study make")
    add_data_argument(ld)
    ld.add_argument("--json", action="store_true", help="print a JSON summary")
    ld.set_defaults(func=run_study_load)
    from puckapp.cli.study_coverage import register as register_coverage

    register_coverage(ssub)
