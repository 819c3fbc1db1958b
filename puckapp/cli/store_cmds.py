"""`puckapp player ...` and `puckapp session ...`, plus the shared --data option for any command.

Other command modules reuse `add_data_argument(parser)` and `open_store_from_args(args)`.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from typing import Any

from puckapp import jsontext
from puckapp.display import printable
from puckapp.errors import PuckappError
from puckapp.store.engine import store_target
from puckapp.store.models import normalised_note
from puckapp.store import (
    DEFAULT_TARGET_DIAMETER_M,
    DEFAULT_TARGET_HEIGHT_M,
    ENV_DATA,
    Session,
    Store,
    add_player,
    create_session,
    delete_player,
    delete_session,
    edit_player,
    get_session,
    list_players,
    list_sessions,
    open_store,
    parse_target,
    resolve_data_dir,
)

Handler = Callable[[argparse.Namespace], int]


# ------------------------------------------------------------------ shared helpers for all commands

def add_data_argument(parser: argparse.ArgumentParser) -> None:
    """Add `--data DIR` (precedence: --data > $PUCKAPP_DATA > the platform's user data dir)."""
    parser.add_argument("--data", metavar="DIR", default=None,
                        help=f"data directory (default: ${ENV_DATA} or the platform user data dir)")
    add_store_argument(parser)


def add_store_argument(parser: argparse.ArgumentParser) -> None:
    """Add `--store URL` (a PostgreSQL store; precedence: --store > --data > $PUCKAPP_STORE > $PUCKAPP_DATA)."""
    parser.add_argument("--store", metavar="URL", default=None,
                        help="PostgreSQL store postgresql://USER@HOST:PORT/DB?sslmode=... (no password in the "
                             "URL: ~/.pgpass, PGPASSFILE or a service file); default $PUCKAPP_STORE")


def open_store_from_args(args: argparse.Namespace, *, create: bool = True) -> Store:
    """Open the store named by args.data; create=False for read-only commands (nothing is created)."""
    cli_value = getattr(args, "data", None)
    url = store_target(getattr(args, "store", None), cli_value)
    if url is not None:  # --data, if given too, is the local folder that caches capture files
        return open_store(url, create=create, local_dir=cli_value or None)
    explicit = bool(cli_value) or bool(os.environ.get(ENV_DATA, "").strip())
    # The platform dir's parents (e.g. ~/.local/share) may be missing on a fresh system: make them.
    return open_store(resolve_data_dir(cli_value), create=create, create_parents=not explicit)


def store_errors(func: Handler) -> Handler:
    """Turn store failures surfacing mid-command (corruption, I/O) into one-line StoreErrors (exit 2)."""
    from puckapp.store.errors import guarded

    return guarded(lambda args: resolve_data_dir(getattr(args, "data", None)))(func)


def confirm(question: str, yes: bool) -> None:
    """Go on if `yes` (--yes) or the user answers y in a terminal; otherwise PuckappError (exit 2)."""
    if yes:
        return
    if not (sys.stdin.isatty() and sys.stderr.isatty()):
        raise PuckappError(f"{question.rstrip('?')}: not confirmed (no terminal to ask); add --yes")
    sys.stderr.write(f"{question} [y/N] ")
    sys.stderr.flush()
    answer = sys.stdin.readline().strip().lower()
    if answer not in ("y", "yes"):
        raise PuckappError("cancelled: nothing changed")


def _print_json(value: Any) -> None:
    sys.stdout.write(jsontext.dumps(value) + "\n")


def _fmt(value: float | None, spec: str, unit: str) -> str:
    return "-" if value is None else f"{value:{spec}} {unit}"


# ------------------------------------------------------------------------------------------ player

def _player_dict(p: Any) -> dict[str, Any]:
    return {"id": p.id, "name": p.name, "hand": p.hand, "notes": p.notes, "n_shots": p.n_shots}


@store_errors
def _player_add(args: argparse.Namespace) -> int:
    with open_store_from_args(args) as store:
        player = add_player(store, args.name, args.hand, args.notes or "")
    if args.json:
        _print_json(_player_dict(player))
    else:
        print(printable(f"added player {player.name} ({player.hand}), id {player.id}"
                        + normalised_note(args.name, player.name)))
    return 0


@store_errors
def _player_list(args: argparse.Namespace) -> int:
    with open_store_from_args(args, create=False) as store:
        players = list_players(store)
    if args.json:
        _print_json([_player_dict(p) for p in players])
        return 0
    if not players:
        print("no players yet (add one with: puckapp player add NAME --hand L|R)")
        return 0
    # Names and notes are shown terminal-safe: an ANSI escape stored in a name must not drive the terminal.
    width = max(4, *(len(printable(p.name)) for p in players))
    print(f"{'ID':>4}  {'NAME':<{width}}  HAND  SHOTS  NOTES")
    for p in players:
        print(f"{p.id:>4}  {printable(p.name):<{width}}  {p.hand:<4}  {p.n_shots:>5}  {printable(p.notes)}")
    return 0


@store_errors
def _player_edit(args: argparse.Namespace) -> int:
    if args.new_name is None and args.hand is None and args.notes is None:
        raise PuckappError("nothing to change: give --name, --hand and/or --notes")
    with open_store_from_args(args) as store:
        player = edit_player(store, args.name, name=args.new_name, hand=args.hand, notes=args.notes)
    if args.json:
        _print_json(_player_dict(player))
    else:
        print(printable(f"player {player.id}: {player.name} ({player.hand})" + (f", {player.notes}" if player.notes else "")
                        + normalised_note(args.new_name, player.name)))
    return 0


@store_errors
def _player_delete(args: argparse.Namespace) -> int:
    with open_store_from_args(args) as store:
        n = delete_player(store, args.name, force=args.force)
    if args.json:
        _print_json({"deleted": args.name, "shots_deleted": n})
    else:
        print(f"deleted player {args.name}" + (f" and {n} shot(s)" if n else ""))
    return 0


# ----------------------------------------------------------------------------------------- session

def _density_fn() -> Callable[[float, float, float], float] | None:
    try:
        from puckapp.physics.air import air_density
    except ImportError:
        return None
    return air_density


def _session_json(store: Store, s: Session) -> dict[str, Any]:
    from puckapp.store import effective_density

    rho, default = effective_density(s)
    return {**s.to_dict(), "air_density_used": rho, "air_density_default": default}


@store_errors
def _session_new(args: argparse.Namespace) -> int:
    if args.like is not None:
        return _session_new_like(args)
    if not args.date:
        raise PuckappError("give --date YYYY-MM-DD (or --like ID to copy a session's setup, dated today)")
    if not args.target:
        raise PuckappError("give at least one --target NAME:DX,DY,DZ (or --like ID to copy a session's targets)")
    targets = [parse_target(t, args.target_diameter, args.target_height) for t in args.target]
    conditions = (args.temperature, args.humidity, args.pressure)
    density_fn = None
    if args.air_density is None and all(v is not None for v in conditions):
        density_fn = _density_fn()
        if density_fn is None:
            sys.stderr.write("puckapp: note: air density not computed (puckapp.physics.air is "
                             "unavailable); give --air-density to store one\n")
    with open_store_from_args(args) as store:
        session = create_session(
            store, date=args.date, facility=args.facility or "", temperature_c=args.temperature,
            humidity_pct=args.humidity, pressure_pa=args.pressure, air_density=args.air_density,
            density_fn=density_fn, reference_marker=args.reference_marker, notes=args.notes or "",
            targets=targets, profile=_profile_arg(args))
        out = _session_json(store, session)
    return _created(args, session, out)


def _created(args: argparse.Namespace, session: Session, out: dict[str, Any]) -> int:
    if args.json:
        _print_json({"id": session.id, **out})
    else:
        like = f" like session {args.like}" if args.like is not None else ""
        names = ", ".join(t.name for t in session.targets)
        given = getattr(args, "facility", None)
        facility = (f"; facility stored as {session.facility!r}" if given is not None and given != session.facility
                    else "")
        print(printable(f"created session {session.id} on {session.date}{like} with targets: {names}; "
                        f"model: {_model_label(session)}{facility}"))
    return 0


def _profile_arg(args: argparse.Namespace) -> str | None:
    """--profile NAME / --no-profile as the name to store ('default': the default model), or None."""
    if getattr(args, "no_profile", False):
        if getattr(args, "profile", None) is not None:
            raise PuckappError("give --profile NAME or --no-profile, not both")
        return "default"
    return getattr(args, "profile", None)


def _model_label(s: Session) -> str:
    return f"model profile '{s.profile}'" if s.profile else "default model"


def add_profile_options(p: argparse.ArgumentParser) -> None:
    """--profile NAME and --no-profile: the model a session's imports, watch mode and re-runs use."""
    g = p.add_argument_group("model")
    g.add_argument("--profile", metavar="NAME",
                   help="the model profile (puckapp calibrate) its imports, watch mode and re-runs use; "
                        "'default' for the default model")
    g.add_argument("--no-profile", action="store_true", help="use the default model (same as --profile default)")


def _session_new_like(args: argparse.Namespace) -> int:
    from datetime import date as _date

    from puckapp.store import new_session_like

    targets = [parse_target(t, args.target_diameter, args.target_height) for t in args.target or []]
    overrides = {k: v for k, v in (("temperature_c", args.temperature), ("humidity_pct", args.humidity),
                                   ("pressure_pa", args.pressure), ("air_density", args.air_density))
                 if v is not None}
    if args.reference_marker is not None:
        overrides["reference_marker"] = args.reference_marker or None
    if _profile_arg(args) is not None:
        overrides["profile"] = _profile_arg(args)
    with open_store_from_args(args) as store:
        session = new_session_like(store, args.like, date=args.date or _date.today().isoformat(),
                                   facility=args.facility, notes=args.notes or "", targets=targets or None,
                                   **overrides)
        out = _session_json(store, session)
    return _created(args, session, out)


def add_session_edit_options(p: argparse.ArgumentParser) -> None:
    """The options of `session edit` (kept together so more can be added, e.g. a model profile)."""
    p.add_argument("--date", metavar="YYYY-MM-DD")
    p.add_argument("--facility", metavar="TEXT")
    g = p.add_argument_group("air (one or more of temperature, humidity, pressure: merged with the stored "
                             "ones, or the standard 0.23 °C, 40.8 %% RH, 101325 Pa if none were stored, "
                             "and the density recomputed)")
    g.add_argument("--temperature", type=float, metavar="C", help="air temperature, °C")
    g.add_argument("--humidity", type=float, metavar="PCT", help="relative humidity, 0-100 %%")
    g.add_argument("--pressure", type=float, metavar="PA", help="air pressure, Pa (e.g. 101325)")
    g.add_argument("--air-density", type=float, metavar="KG_M3", help="air density to store instead")
    g.add_argument("--clear-air", action="store_true",
                   help="remove the conditions and density (the model then uses 1.29 kg/m³)")
    p.add_argument("--reference-marker", metavar="NAME", help="the fixed reference marker ('' clears it)")
    p.add_argument("--notes", metavar="TEXT")
    t = p.add_argument_group("targets")
    t.add_argument("--add-target", action="append", default=[], metavar="NAME:DX,DY,DZ",
                   help="a new target and its offset c from the reference marker, m (repeatable)")
    t.add_argument("--edit-target", action="append", default=[], metavar="NAME:DX,DY,DZ|NAME:KEY=V,...",
                   help="change a target: a new offset, or keys name, dx, dy, dz, diameter, height "
                        "(m), e.g. near:dy=6.1 or near:name=close (repeatable)")
    t.add_argument("--remove-target", action="append", default=[], metavar="NAME",
                   help="remove a target without shots (repeatable)")
    t.add_argument("--target-diameter", type=float, default=DEFAULT_TARGET_DIAMETER_M, metavar="M",
                   help=f"diameter of added targets, m (default {DEFAULT_TARGET_DIAMETER_M})")
    t.add_argument("--target-height", type=float, default=DEFAULT_TARGET_HEIGHT_M, metavar="M",
                   help=f"centre height of added targets, m (default {DEFAULT_TARGET_HEIGHT_M})")
    add_profile_options(p)


def parse_target_change(text: str):
    """NAME:DX,DY,DZ or NAME:key=value,... (keys name, dx, dy, dz, diameter, height) as a TargetChange."""
    from puckapp.store import TargetChange

    name, sep, rest = (text or "").partition(":")
    if not sep or not name.strip() or not rest.strip():
        raise PuckappError(f"--edit-target must look like NAME:DX,DY,DZ or NAME:KEY=VALUE,..., got {text!r}")
    if "=" not in rest:
        spec = parse_target(text)
        return TargetChange(name.strip(), offset=tuple(spec.offset))  # type: ignore[arg-type]
    values: dict[str, str] = {}
    for item in rest.split(","):
        key, eq, val = item.partition("=")
        key = key.strip().lower()
        if not eq or key not in ("name", "dx", "dy", "dz", "diameter", "height"):
            raise PuckappError(f"--edit-target {text!r}: unknown entry {item!r} "
                               "(keys: name, dx, dy, dz, diameter, height)")
        values[key] = val.strip()

    def num(key: str) -> float | None:
        if key not in values:
            return None
        try:
            return float(values[key])
        except ValueError:
            raise PuckappError(f"--edit-target {text!r}: {key} must be a number (m), got {values[key]!r}") from None
    offset = None
    if any(k in values for k in ("dx", "dy", "dz")):
        offset = (num("dx"), num("dy"), num("dz"))
    return TargetChange(name.strip(), new_name=values.get("name"), offset=offset,  # type: ignore[arg-type]
                        diameter_m=num("diameter"), height_m=num("height"))


# The conditions `session edit --temperature` (alone) assumes for the two not given when the session
# has none: the thesis's rink, whose air density (1.29 kg/m³) the model uses when a session has none.
STANDARD_AIR = (0.23, 40.8, 101325.0)  # °C, % RH, Pa


def session_edit_from_args(args: argparse.Namespace, current: Session | None = None):
    """The SessionEdit the `session edit` options ask for (partial offsets filled from `current`)."""
    import dataclasses

    from puckapp.store import SessionEdit

    changes = []
    for text in args.edit_target:
        ch = parse_target_change(text)
        if ch.offset is not None and None in ch.offset and current is not None:
            old = current.target(ch.name).offset
            ch = dataclasses.replace(ch, offset=tuple(o if n is None else n for n, o in zip(ch.offset, old)))
        changes.append(ch)
    t, rh, pa = args.temperature, args.humidity, args.pressure
    if any(v is not None for v in (t, rh, pa)) and not all(v is not None for v in (t, rh, pa)) \
            and not args.clear_air:
        # one or two conditions given: the others stay as stored, else the standard ones
        t0, rh0, pa0 = ((current.temperature_c, current.humidity_pct, current.pressure_pa)
                        if current is not None and current.temperature_c is not None else STANDARD_AIR)
        t = t0 if t is None else t
        rh = rh0 if rh is None else rh
        pa = pa0 if pa is None else pa
    return SessionEdit(
        date=args.date, facility=args.facility, temperature_c=t, humidity_pct=rh,
        pressure_pa=pa, air_density=args.air_density, clear_air=args.clear_air,
        reference_marker=args.reference_marker, notes=args.notes,
        add_targets=tuple(parse_target(t, args.target_diameter, args.target_height) for t in args.add_target),
        edit_targets=tuple(changes), remove_targets=tuple(args.remove_target), profile=_profile_arg(args))


@store_errors
def _session_edit(args: argparse.Namespace) -> int:
    from puckapp.store import SessionEdit, edit_session

    with open_store_from_args(args) as store:
        current = get_session(store, args.id)
        edit = session_edit_from_args(args, current)
        if edit == SessionEdit():
            raise PuckappError("nothing to change: give --date, --facility, air, --reference-marker, "
                               "--notes, target options or --profile (see --help)")
        res = edit_session(store, args.id, edit, density_fn=_density_fn())
        out = _session_json(store, res.session)
    if args.json:
        _print_json({"session": out, "changed": list(res.changed), "reanalysed": res.reanalysed,
                     "profile_changed": res.profile_changed})
        return 0
    if not res.changed:
        print(f"session {args.id}: nothing changed (the values given are the stored ones)")
        return 0
    print(printable(f"session {args.id}: " + "; ".join(res.changed)))
    if res.profile_changed:
        print(printable(f"re-analysed {res.reanalysed} shot(s) with the {_model_label(res.session)}; "
                        "its imports and watch mode use it from now on"))
    else:
        print(f"re-analysed {res.reanalysed} shot(s) with the new setup" if res.reanalysed
              else "no shot's prediction changed")
    return 0


@store_errors
def _session_delete(args: argparse.Namespace) -> int:
    with open_store_from_args(args) as store:
        s = get_session(store, args.id)
        what = f"session {s.id} ({s.date}" + (f", {s.facility}" if s.facility else "") + ")"
        confirm(f"Delete {what}" + (f" and its {s.n_shots} shot(s)" if s.n_shots else "") + "?", args.yes)
        n = delete_session(store, s.id, force=True)
    if args.json:
        _print_json({"deleted": args.id, "shots_deleted": n})
    else:
        print(f"deleted {what}" + (f" and {n} shot(s)" if n else ""))
    return 0


@store_errors
def _session_list(args: argparse.Namespace) -> int:
    with open_store_from_args(args, create=False) as store:
        sessions = list_sessions(store)
        rows = [_session_json(store, s) for s in sessions]
    if args.json:
        _print_json(rows)
        return 0
    if not sessions:
        print("no sessions yet (create one with: puckapp session new --date YYYY-MM-DD --target NAME:DX,DY,DZ)")
        return 0
    model_w = max(5, *(len(printable(s.profile or "default")) for s in sessions))
    print(f"{'ID':>4}  DATE        SHOTS  RHO (kg/m³)  {'MODEL':<{model_w}}  TARGETS  FACILITY")
    for s, row in zip(sessions, rows):
        rho = f"{row['air_density_used']:.4f}" + ("*" if row["air_density_default"] else " ")
        targets = ",".join(t.name for t in s.targets) or "-"
        model = printable(s.profile or "default")
        print(printable(f"{s.id:>4}  {s.date}  {s.n_shots:>5}  {rho:>12}  {model:<{model_w}}  {targets:<7}  "
                        f"{s.facility}"))
    if any(r["air_density_default"] for r in rows):
        print("* no air conditions stored: the model uses its default density")
    return 0


def _describe_session(s: Session, profile=None) -> str:
    lines = [f"session {s.id}: {s.date}" + (f" at {s.facility}" if s.facility else "")]
    lines.append("  model: " + (f"profile {profile.summary()}" if profile is not None else
                                "the default model (no profile; set one with --profile)"))
    if s.temperature_c is not None:
        lines.append(f"  air: {s.temperature_c:g} °C, {s.humidity_pct:g} % RH, {s.pressure_pa:g} Pa")
    from puckapp.store import effective_density

    rho, default = effective_density(s)
    lines.append(f"  air density: {rho:.4f} kg/m³" + (" (the default: no air conditions stored)" if default else ""))
    lines.append(f"  reference marker: {s.reference_marker or '-'}")
    lines.append("  targets (offset c from the reference marker, cm):" if s.targets else "  targets: none")
    for t in s.targets:
        dx, dy, dz = (100 * v for v in t.offset)
        lines.append(f"    {t.name}: c = ({dx:+.1f}, {dy:+.1f}, {dz:+.1f}) cm, diameter "
                     f"{100 * t.diameter_m:.1f} cm, height {100 * t.height_m:.1f} cm")
    lines.append(f"  shots: {s.n_shots}")
    if s.notes:
        lines.append(f"  notes: {s.notes}")
    return "\n".join(lines)


@store_errors
def _session_show(args: argparse.Namespace) -> int:
    from puckapp.store.profiles import get_profile

    with open_store_from_args(args, create=False) as store:
        session = get_session(store, args.id)
        out = _session_json(store, session)
        profile = get_profile(store, session.profile_id) if session.profile_id is not None else None
    if profile is not None:
        out["profile_parameters"] = dict(profile.parameters)
    if args.json:
        _print_json(out)
    else:
        print("\n".join(printable(line) for line in _describe_session(session, profile).split("\n")))
    return 0


# -------------------------------------------------------------------------------------- register

def _hand(text: str) -> str:
    hand = text.strip().upper()
    if hand not in ("L", "R"):
        raise argparse.ArgumentTypeError(f"hand must be L or R, got {text!r}")
    return hand


def _leaf(sub: Any, name: str, help_text: str, func: Handler, json_flag: bool = True) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=help_text, description=help_text)
    add_data_argument(p)
    if json_flag:
        p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=func)
    return p


def register(subparsers: Any) -> None:
    player = subparsers.add_parser("player", help="add, list, edit or delete players",
                                   description="Manage players.")
    psub = player.add_subparsers(dest="player_command", metavar="ACTION")
    player.set_defaults(func=lambda args: (player.print_help(), 0)[1])

    p = _leaf(psub, "add", "add a player", _player_add)
    p.add_argument("name", metavar="NAME")
    p.add_argument("--hand", type=_hand, required=True, metavar="L|R", help="shooting side")
    p.add_argument("--notes", metavar="TEXT")

    _leaf(psub, "list", "list players with their shot counts", _player_list)

    p = _leaf(psub, "edit", "rename a player or change hand or notes", _player_edit)
    p.add_argument("name", metavar="NAME")
    p.add_argument("--name", dest="new_name", metavar="NEW", help="new name")
    p.add_argument("--hand", type=_hand, metavar="L|R")
    p.add_argument("--notes", metavar="TEXT")

    p = _leaf(psub, "delete", "delete a player (refused while they have shots, unless --force)", _player_delete)
    p.add_argument("name", metavar="NAME")
    p.add_argument("--force", action="store_true", help="also delete the player's shots")

    session = subparsers.add_parser("session", help="create, list, show, edit or delete sessions",
                                    description="Manage sessions and their target setups.")
    ssub = session.add_subparsers(dest="session_command", metavar="ACTION")
    session.set_defaults(func=lambda args: (session.print_help(), 0)[1])

    p = _leaf(ssub, "new", "create a session with its targets", _session_new)
    p.add_argument("--like", type=int, metavar="ID",
                   help="copy facility, air, reference marker, targets and model profile of session ID "
                        "(date: today); options given override them")
    p.add_argument("--date", metavar="YYYY-MM-DD")
    p.add_argument("--facility", metavar="TEXT")
    p.add_argument("--temperature", type=float, metavar="C", help="air temperature, °C")
    p.add_argument("--humidity", type=float, metavar="PCT", help="relative humidity, 0-100 %%")
    p.add_argument("--pressure", type=float, metavar="PA", help="air pressure, Pa (e.g. 101325)")
    p.add_argument("--air-density", type=float, metavar="KG_M3",
                   help="air density to store (default: computed from the three conditions)")
    p.add_argument("--reference-marker", metavar="NAME", help="name of the fixed reference marker")
    p.add_argument("--target", action="append", metavar="NAME:DX,DY,DZ",
                   help="a target and its offset c from the reference marker, m (repeatable)")
    p.add_argument("--target-diameter", type=float, default=DEFAULT_TARGET_DIAMETER_M, metavar="M",
                   help=f"target diameter, m (default {DEFAULT_TARGET_DIAMETER_M})")
    p.add_argument("--target-height", type=float, default=DEFAULT_TARGET_HEIGHT_M, metavar="M",
                   help=f"height of the target centre above the ice, m (default {DEFAULT_TARGET_HEIGHT_M})")
    p.add_argument("--notes", metavar="TEXT")
    add_profile_options(p)

    _leaf(ssub, "list", "list sessions", _session_list)

    p = _leaf(ssub, "show", "show one session with its targets", _session_show)
    p.add_argument("id", type=int, metavar="ID")

    p = _leaf(ssub, "edit", "change a session's date, facility, air, reference marker, targets or model",
              _session_edit)
    p.description = ("Change a session in one step (recorded in the audit log). A change that moves "
                     "predictions (air density, reference marker, a target's offset, the model profile) "
                     "re-analyses the affected shots from their stored captures and says how many.")
    p.add_argument("id", type=int, metavar="ID")
    add_session_edit_options(p)

    p = _leaf(ssub, "delete", "delete a session, its targets and its shots (asks, or --yes)", _session_delete)
    p.add_argument("id", type=int, metavar="ID")
    p.add_argument("--yes", action="store_true", help="do not ask")
