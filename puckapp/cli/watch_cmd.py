"""`puckapp watch DIR`: the headless watch mode for a capture PC with no terminal UI open.

One line per outcome on stdout (one JSON object per line with --json: file, status
ok/excluded/error/duplicate/waiting (the store is unreachable: the file is kept and stored later), shot_id,
reasons, plus message, session, player, shot_type, target, final, replaced, first_seen); what it is
doing goes to stderr. Each file goes to the assignment in force when it was FIRST SEEN (recorded in
the store, so a watcher restarted with another --player keeps it for a file already begun:
`first_seen` says when and to whom). Runs until SIGINT or SIGTERM and exits 0 on either, after the
file being imported (if any) is stored completely; exits 1 when the watched session (or its target)
is deleted or edited away, saying so.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from puckapp import jsontext
from puckapp.cli.common import positive
from puckapp.cli.store_cmds import add_data_argument, open_store_from_args, store_errors
from puckapp.errors import PuckappError


def _say(text: str) -> None:
    sys.stderr.write(f"puckapp watch: {text}\n")
    sys.stderr.flush()


def outcome_line(o) -> str:
    """The text line of one outcome."""
    name = Path(o.file).name
    where = f" ({o.assignment.label()}, session {o.assignment.session_id})" if o.assignment else ""
    if o.status == "error":
        return f"{name}: error: {o.message}" + ("" if o.final else " (retried when the file changes)")
    if o.status == "duplicate":
        return f"{name}: duplicate: {o.message}"
    if o.status == "waiting":
        return f"{name}: waiting: {o.message}"
    return f"{name}: {o.status} shot {o.shot_id}{where}: {str(o.message).removeprefix(f'{o.status}: ')}"


@store_errors
def _watch(args: argparse.Namespace) -> int:
    from puckapp.store import get_player, get_session
    from puckapp.store.models import check_shot_type
    from puckapp.store.watch import Assignment, check_settle, find_backlog, watch_loop

    folder = Path(args.folder).expanduser()
    if not folder.is_dir():
        raise PuckappError(f"cannot watch {folder}: not a folder")
    settle = check_settle(args.settle)
    stop = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        if not stop.is_set():
            _say(f"{signal.Signals(signum).name}: stopping after the current file")
        stop.set()

    with open_store_from_args(args) as store:
        session = get_session(store, args.session)
        target = session.target(args.target)
        player = get_player(store, args.player)
        assignment = Assignment(session.id, player.name, check_shot_type(args.shot_type), target.name)
        backlog = find_backlog(store, folder)
        if backlog:
            _say(f"{len(backlog)} capture file(s) in {folder} not imported yet: "
                 + ("skipped (--skip-existing)" if args.skip_existing else "importing them first")
                 + ": " + ", ".join(p.name for p in backlog))
        old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            from puckapp.display import printable
            from puckapp.store.importer import session_model

            model = session_model(store, session).label()
            _say(printable(f"watching {folder} as session {session.id}, {assignment.label()}; {model}; "
                           f"settle {settle:g} s; Ctrl+C stops"))

            def emit(o) -> None:
                sys.stdout.write((jsontext.dumps(o.to_json()) if args.json else outcome_line(o)) + "\n")
                sys.stdout.flush()

            def waiting(names: list[str], why: str) -> None:
                _say(f"{len(names)} file(s) wait: {why}")

            def store_state(error: str | None, held: set[str]) -> None:
                if error is not None:
                    _say(printable(f"the store is unreachable: {error}; new files are kept in {folder} "
                                   f"and stored when it is back (Ctrl+C still stops)"))
                else:
                    _say(f"the store is back: storing the {len(held)} file(s) kept meanwhile")

            why = watch_loop(store, folder, assignment, stop, emit, settle_s=settle, poll_s=args.poll,
                             skip=backlog if args.skip_existing else (), on_waiting=waiting,
                             on_store=store_state)
        finally:
            for s, h in old.items():
                signal.signal(s, h)
    if why:
        _say(why)
        return 1
    _say("stopped")
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "watch", help="import each capture landing in a folder (headless watch mode)",
        description="Watch DIR and import each capture file once its size and modification time have "
                    "not changed for the settle time. Files already in DIR that are not imported yet "
                    "(by content) are imported first, unless --skip-existing. A file that fails (e.g. "
                    "still being written) is reported once and retried when it changes. Runs until "
                    "Ctrl+C or SIGTERM; exits 0 on either, after the file being imported is stored. "
                    "Each file goes to the assignment in force when it was first seen, even if a "
                    "watcher restarted with another --player finishes it; exits 1 if the session "
                    "is deleted meanwhile.")
    p.add_argument("folder", metavar="DIR", help="the folder the capture software exports to")
    p.add_argument("--session", type=int, required=True, metavar="ID")
    p.add_argument("--player", required=True, metavar="NAME")
    p.add_argument("--shot-type", required=True, choices=["wrist", "slap"])
    p.add_argument("--target", required=True, metavar="NAME", help="a target of the session")
    p.add_argument("--settle", type=float, default=1.0, metavar="S",
                   help="seconds a file's size and mtime must stay unchanged before it is read (default 1)")
    p.add_argument("--poll", type=positive, default=0.25, metavar="S", help="seconds between looks at the folder")
    p.add_argument("--skip-existing", action="store_true",
                   help="leave the files already in DIR alone (only new ones are imported)")
    add_data_argument(p)
    p.add_argument("--json", action="store_true", help="one JSON object per outcome, one per line")
    p.set_defaults(func=_watch)
