"""`puckapp shot ...` (list, show, move, exclude, include, delete, undo-import) and `puckapp audit`.

Every change is one transaction recorded in the audit log; bad input (an unknown id, a target the
session lacks, an unknown player) is a one-line error, exit 2, and changes nothing.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from puckapp import jsontext
from puckapp.cli.store_cmds import add_data_argument, confirm, open_store_from_args, store_errors
from puckapp.errors import PuckappError
from puckapp.store.models import STATUSES, Shot


def _out(value: Any) -> None:
    sys.stdout.write(jsontext.dumps(value) + "\n")


def _num(value: Any, spec: str = "+.1f") -> str:
    return "-" if value is None else format(float(value), spec)


def shot_line(s: Shot) -> dict[str, str]:
    p = s.prediction
    x, z, r = (p.x_cm, p.z_cm, p.radial_cm) if p is not None else (None, None, None)
    return {"ID": str(s.id), "PLAYER": s.player, "TYPE": s.shot_type, "TARGET": s.target, "STATUS": s.status,
            "X_CM": _num(x), "Z_CM": _num(z), "R_CM": _num(r, ".1f"),
            "FILE": s.original_name, "REASON": "; ".join(s.reasons)}


def _table(rows: list[dict[str, str]]) -> str:
    if not rows:
        return ""
    cols = list(rows[0])
    width = {c: max(len(c), *(len(r[c]) for r in rows)) for c in cols}
    right = {"ID", "X_CM", "Z_CM", "R_CM"}

    def line(r: dict[str, str]) -> str:
        return "  ".join(r[c].rjust(width[c]) if c in right else r[c].ljust(width[c])
                         for c in cols).rstrip()
    return "\n".join([line({c: c for c in cols})] + [line(r) for r in rows])


def describe_shot(s: Shot) -> str:
    lines = [f"shot {s.id}: {s.player}, {s.shot_type}, target {s.target}, session {s.session_id}",
             f"  file: {s.original_name} ({s.format}), stored as {s.capture_file}",
             f"  status: {s.status}"]
    if s.excluded_by_staff:
        lines.append(f"  excluded by staff: {s.manual_exclusion} ({s.manual_excluded_at})")
    for r in s.exclusions:
        lines.append(f"  excluded automatically: {r}")
    launch = s.launch
    if launch.speed_mps is not None:
        lines.append(f"  launch: {launch.speed_mps:.1f} m/s, spin {_num(launch.spin_rps, '.1f')} "
                     f"rev/s, angle of attack {_num(launch.aoa_deg, '.1f')} deg")
    p = s.prediction
    if p is not None and p.xz_cm is not None:
        lines.append(f"  impact: x {p.x_cm:+.1f} cm, z {p.z_cm:+.1f} cm, radial {_num(p.radial_cm, '.1f')} cm"
                     + (" (hit the ice first)" if p.hit_ice else ""))
    lines.append(f"  imported {s.created_at}" + (f" in batch {s.batch_id}" if s.batch_id else "")
                 + (f", changed {s.updated_at}" if s.updated_at != s.created_at else ""))
    return "\n".join(lines)


@store_errors
def _list(args: argparse.Namespace) -> int:
    from puckapp.store import list_shots

    with open_store_from_args(args, create=False) as store:
        shots = list_shots(store, args.session, args.player, args.status)
    shots = [s for s in shots if (args.target is None or s.target.casefold() == args.target.casefold())
             and (args.shot_type is None or s.shot_type == args.shot_type)]
    if args.json:
        _out([s.to_dict() for s in shots])
    elif not shots:
        print(f"no shots in session {args.session} for this choice")
    else:
        print(_table([shot_line(s) for s in shots]))
    return 0


@store_errors
def _show(args: argparse.Namespace) -> int:
    from puckapp.store import get_shot

    with open_store_from_args(args, create=False) as store:
        shot = get_shot(store, args.id)
    if args.json:
        _out(shot.to_dict())
    else:
        print(describe_shot(shot))
    return 0


@store_errors
def _move(args: argparse.Namespace) -> int:
    from puckapp.store import move_shots

    with open_store_from_args(args) as store:
        res = move_shots(store, args.ids, player=args.player, session_id=args.session,
                         shot_type=args.shot_type, target=args.target)
    if args.json:
        _out({"moved": [s.id for s in res.shots], "reanalysed": res.reanalysed, "summary": res.summary,
              "shots": [s.to_dict() for s in res.shots]})
    else:
        print(res.summary)
    return 0


@store_errors
def _exclude(args: argparse.Namespace) -> int:
    from puckapp.store import exclude_shots

    with open_store_from_args(args) as store:
        shots = exclude_shots(store, args.ids, args.reason)
    if args.json:
        _out({"excluded": [s.id for s in shots], "reason": shots[0].manual_exclusion})
    else:
        print(f"excluded {', '.join(str(s.id) for s in shots)} by staff: {shots[0].manual_exclusion}")
    return 0


@store_errors
def _include(args: argparse.Namespace) -> int:
    from puckapp.store import include_shots

    with open_store_from_args(args) as store:
        shots = include_shots(store, args.ids)
    if args.json:
        _out({"included": [s.id for s in shots], "status": {str(s.id): s.status for s in shots}})
    else:
        print("included again: " + ", ".join(f"shot {s.id} ({s.status})" for s in shots))
    return 0


@store_errors
def _delete(args: argparse.Namespace) -> int:
    from puckapp.store import delete_shots
    from puckapp.store.corrections import get_shots

    with open_store_from_args(args) as store:
        get_shots(store, args.ids)  # every id exists, before asking
        confirm(f"Delete shot(s) {', '.join(map(str, args.ids))} and their stored captures?", args.yes)
        shots = delete_shots(store, args.ids)
    if args.json:
        _out({"deleted": [s.id for s in shots]})
    else:
        print("deleted " + ", ".join(f"shot {s.id} ({s.original_name})" for s in shots))
    return 0


@store_errors
def _undo(args: argparse.Namespace) -> int:
    from puckapp.store import last_batch, undo_import
    from puckapp.store.batches import get_batch

    with open_store_from_args(args) as store:
        batch = last_batch(store) if args.batch is None else get_batch(store, args.batch)
        if batch is None:
            raise PuckappError("no import to undo" if args.batch is None else f"no import batch {args.batch}")
        if not batch.shot_ids:
            raise PuckappError(f"import batch {batch.id} has no shots left to undo")
        confirm(f"Undo import batch {batch.id} ({batch.source}, {batch.started_at}): delete its "
                f"{len(batch.shot_ids)} shot(s) {', '.join(map(str, batch.shot_ids))}?", args.yes)
        done = undo_import(store, batch.id)
    if args.json:
        _out({"batch": done.id, "deleted": list(done.shot_ids)})
    else:
        print(f"undid import batch {done.id}: deleted {len(done.shot_ids)} shot(s) "
              f"{', '.join(map(str, done.shot_ids))}")
    return 0


@store_errors
def _audit(args: argparse.Namespace) -> int:
    from puckapp.store import list_audit
    from puckapp.store.audit import list_session_audit

    with open_store_from_args(args, create=False) as store:
        if args.shot is None and args.session is not None:  # the session and every change to its shots
            entries = list_session_audit(store, args.session, limit=args.limit)
        else:
            entity, eid = ("shot", args.shot) if args.shot is not None else (None, None)
            entries = list_audit(store, entity=entity, entity_id=eid, limit=args.limit)
    if args.json:
        _out([e.to_dict() for e in entries])
    elif not entries:
        print("no changes recorded yet")
    else:
        for e in entries:
            print(f"{e.at}  {e.action:<15} {e.summary}")
    return 0


def _ids(p: argparse.ArgumentParser, many: bool = True) -> None:
    if many:
        p.add_argument("ids", nargs="+", type=int, metavar="ID", help="shot id(s)")
    else:
        p.add_argument("id", type=int, metavar="ID", help="shot id")


def _leaf(sub: Any, name: str, help_text: str, func, description: str | None = None) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=help_text, description=description or help_text)
    add_data_argument(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=func)
    return p


def register(subparsers: Any) -> None:
    shot = subparsers.add_parser("shot", help="list, show and correct stored shots",
                                 description="List and show stored shots; move them to another player, "
                                             "session, shot type or target; exclude or include them by hand; "
                                             "delete them; undo the last import. Every change is recorded in "
                                             "the audit log (puckapp audit).")
    sub = shot.add_subparsers(dest="shot_command", metavar="ACTION")
    shot.set_defaults(func=lambda args: (shot.print_help(), 0)[1])

    p = _leaf(sub, "list", "list a session's shots", _list)
    p.add_argument("--session", type=int, required=True, metavar="ID")
    p.add_argument("--player", metavar="NAME")
    p.add_argument("--status", choices=STATUSES, help="only shots with this status")
    p.add_argument("--shot-type", choices=["wrist", "slap"])
    p.add_argument("--target", metavar="NAME")

    p = _leaf(sub, "show", "show one shot", _show)
    _ids(p, many=False)

    p = _leaf(sub, "move", "reassign shots (re-analysed when the session or target changes)", _move,
              "Reassign shots to another player, session, shot type and/or target in one change. A new "
              "session or target re-analyses each shot from its stored capture (the target centre moves). "
              "With --session but no --target each shot keeps its target's name, which the session must have.")
    _ids(p)
    p.add_argument("--player", metavar="NAME")
    p.add_argument("--session", type=int, metavar="ID")
    p.add_argument("--shot-type", choices=["wrist", "slap"])
    p.add_argument("--target", metavar="NAME")

    p = _leaf(sub, "exclude", "exclude shots by hand (reports count them as excluded by staff)", _exclude)
    _ids(p)
    p.add_argument("--reason", required=True, metavar="TEXT", help="why (kept with the shot)")

    p = _leaf(sub, "include", "lift a staff exclusion (automatic exclusions stay)", _include)
    _ids(p)

    p = _leaf(sub, "delete", "delete shots and their stored captures (asks, or --yes)", _delete)
    _ids(p)
    p.add_argument("--yes", action="store_true", help="do not ask")

    p = _leaf(sub, "undo-import", "delete the shots of the last import (asks, or --yes)", _undo,
              "Undo the last import: delete the shots it stored. A `puckapp import` run, a TUI import "
              "and each file landing in watch mode are one import each.")
    p.add_argument("--batch", type=int, metavar="N", help="this import batch instead of the last one")
    p.add_argument("--yes", action="store_true", help="do not ask")

    a = _leaf(subparsers, "audit", "the log of changes to the stored data", _audit,
              "What changed and when: imports, moves, exclusions, deletions, session and player edits, profiles, repairs; newest first.")
    a.add_argument("--shot", type=int, metavar="ID", help="only changes of this shot")
    a.add_argument("--session", type=int, metavar="ID", help="only changes of this session and of its shots (imports, moves, exclusions, deletions...)")
    a.add_argument("--limit", type=int, default=50, metavar="N", help="at most N entries (default 50)")
