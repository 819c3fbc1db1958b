"""`puckapp player ...` and `puckapp session ...`, plus the shared --data option for any command.

Other command modules reuse `add_data_argument(parser)` and `open_store_from_args(args)`.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sqlite3
import sys
from collections.abc import Callable
from typing import Any

from puckapp.display import printable
from puckapp.errors import PuckappError
from puckapp.store import (
    DEFAULT_TARGET_DIAMETER_M,
    DEFAULT_TARGET_HEIGHT_M,
    ENV_DATA,
    Session,
    Store,
    add_player,
    create_session,
    delete_player,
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


def open_store_from_args(args: argparse.Namespace, *, create: bool = True) -> Store:
    """Open the store named by args.data; create=False for read-only commands (nothing is created)."""
    cli_value = getattr(args, "data", None)
    explicit = bool(cli_value) or bool(os.environ.get(ENV_DATA, "").strip())
    # The platform dir's parents (e.g. ~/.local/share) may be missing on a fresh system: make them.
    return open_store(resolve_data_dir(cli_value), create=create, create_parents=not explicit)


def store_errors(func: Handler) -> Handler:
    """Turn SQLite errors surfacing mid-command (corruption, I/O) into one-line PuckappErrors."""
    @functools.wraps(func)
    def wrapper(args: argparse.Namespace) -> int:
        try:
            return func(args)
        except sqlite3.DatabaseError as exc:
            where = resolve_data_dir(getattr(args, "data", None))
            damaged = not isinstance(exc, sqlite3.OperationalError)  # "malformed", "not a database", ...
            hint = f" (the database is damaged: run `puckapp doctor --data {where}`)" if damaged else ""
            raise PuckappError(f"database in {where} failed: {exc}{hint}") from None
    return wrapper


def _print_json(value: Any) -> None:
    sys.stdout.write(json.dumps(value) + "\n")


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
        print(printable(f"added player {player.name} ({player.hand}), id {player.id}"))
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
        print(f"player {player.id}: {player.name} ({player.hand})" + (f", {player.notes}" if player.notes else ""))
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


@store_errors
def _session_new(args: argparse.Namespace) -> int:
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
            targets=targets)
    if args.json:
        _print_json({"id": session.id, **session.to_dict()})
    else:
        names = ", ".join(t.name for t in session.targets)
        print(f"created session {session.id} on {session.date} with targets: {names}")
    return 0


@store_errors
def _session_list(args: argparse.Namespace) -> int:
    with open_store_from_args(args, create=False) as store:
        sessions = list_sessions(store)
    if args.json:
        _print_json([s.to_dict() for s in sessions])
        return 0
    if not sessions:
        print("no sessions yet (create one with: puckapp session new --date YYYY-MM-DD --target NAME:DX,DY,DZ)")
        return 0
    print(f"{'ID':>4}  DATE        SHOTS  RHO (kg/m^3)  TARGETS  FACILITY")
    for s in sessions:
        rho = "-" if s.air_density is None else f"{s.air_density:.4f}"
        targets = ",".join(t.name for t in s.targets) or "-"
        print(printable(f"{s.id:>4}  {s.date}  {s.n_shots:>5}  {rho:>12}  {targets:<7}  {s.facility}"))
    return 0


def _describe_session(s: Session) -> str:
    lines = [f"session {s.id}: {s.date}" + (f" at {s.facility}" if s.facility else "")]
    if s.temperature_c is not None:
        lines.append(f"  air: {s.temperature_c:g} degC, {s.humidity_pct:g} % RH, {s.pressure_pa:g} Pa")
    lines.append(f"  air density: {_fmt(s.air_density, '.4f', 'kg/m^3')}")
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
    with open_store_from_args(args, create=False) as store:
        session = get_session(store, args.id)
    if args.json:
        _print_json(session.to_dict())
    else:
        print("\n".join(printable(line) for line in _describe_session(session).split("\n")))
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

    session = subparsers.add_parser("session", help="create, list or show sessions",
                                    description="Manage sessions and their target setups.")
    ssub = session.add_subparsers(dest="session_command", metavar="ACTION")
    session.set_defaults(func=lambda args: (session.print_help(), 0)[1])

    p = _leaf(ssub, "new", "create a session with its targets", _session_new)
    p.add_argument("--date", required=True, metavar="YYYY-MM-DD")
    p.add_argument("--facility", metavar="TEXT")
    p.add_argument("--temperature", type=float, metavar="C", help="air temperature, degC")
    p.add_argument("--humidity", type=float, metavar="PCT", help="relative humidity, 0-100 %%")
    p.add_argument("--pressure", type=float, metavar="PA", help="air pressure, Pa (e.g. 101325)")
    p.add_argument("--air-density", type=float, metavar="KG_M3",
                   help="air density to store (default: computed from the three conditions)")
    p.add_argument("--reference-marker", metavar="NAME", help="name of the fixed reference marker")
    p.add_argument("--target", action="append", required=True, metavar="NAME:DX,DY,DZ",
                   help="a target and its offset c from the reference marker, m (repeatable)")
    p.add_argument("--target-diameter", type=float, default=DEFAULT_TARGET_DIAMETER_M, metavar="M",
                   help=f"target diameter, m (default {DEFAULT_TARGET_DIAMETER_M})")
    p.add_argument("--target-height", type=float, default=DEFAULT_TARGET_HEIGHT_M, metavar="M",
                   help=f"height of the target centre above the ice, m (default {DEFAULT_TARGET_HEIGHT_M})")
    p.add_argument("--notes", metavar="TEXT")

    _leaf(ssub, "list", "list sessions", _session_list)

    p = _leaf(ssub, "show", "show one session with its targets", _session_show)
    p.add_argument("id", type=int, metavar="ID")
