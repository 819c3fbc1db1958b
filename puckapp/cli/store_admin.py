"""`puckapp store init|status|copy`: create or migrate a store, show what it holds, move an SQLite
data directory into a PostgreSQL store."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from puckapp.cli.store_cmds import add_data_argument, add_store_argument, open_store_from_args, store_errors
from puckapp.display import printable
from puckapp.errors import PuckappError


def _url(args: argparse.Namespace, option: str = "--store") -> str:
    from puckapp.store.engine import store_target

    url = store_target(getattr(args, "store", None), None)
    if url is None:
        raise PuckappError(f"{option} postgresql://USER@HOST:PORT/DB is required (or $PUCKAPP_STORE)")
    return url


@store_errors
def _init(args: argparse.Namespace) -> int:
    from puckapp.store.admin import init_store, status
    from puckapp.store.engine import store_target

    url = store_target(getattr(args, "store", None), args.data)
    if url is None:  # an SQLite data directory: opening creates and migrates it
        if args.roles:
            raise PuckappError("--roles needs a PostgreSQL store (--store URL)")
        with open_store_from_args(args) as store:
            out = {**status(store), "roles": []}
    else:
        out = init_store(url, roles=args.roles)
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        roles = f"; roles {', '.join(out['roles'])}" if out["roles"] else ""
        print(printable(f"store {out['store']} ready: {out['engine']}, schema version {out['schema_version']}{roles}"))
    return 0


@store_errors
def _status(args: argparse.Namespace) -> int:
    from puckapp.store.admin import status

    with open_store_from_args(args, create=False) as store:
        out = status(store)
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        print(printable(f"store {out['store']}: {out['engine']}, schema version {out['schema_version']}, "
                        f"{out['players']} player(s), {out['sessions']} session(s), {out['shots']} shot(s), "
                        f"{out['captures']} capture(s)"))
    return 0


@store_errors
def _copy(args: argparse.Namespace) -> int:
    from puckapp.store.admin import copy_store
    from puckapp.store.engine import is_url, store_target

    if not is_url(args.to):
        raise PuckappError("--to: give a PostgreSQL URI postgresql://USER@HOST:PORT/DB")
    url = store_target(args.to, None)
    out = copy_store(args.source, url)  # type: ignore[arg-type]
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        print(printable(f"copied {args.source} to {out['to']}: {out['players']} player(s), {out['sessions']} "
                        f"session(s), {out['shots']} shot(s), {out['captures']} capture(s), {out['profiles']} "
                        f"profile(s), {out['audit_log']} audit entr(ies); counts and every sha256 verified"))
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "store", help="create, inspect or copy a store (SQLite folder or PostgreSQL)",
        description="Stores: an SQLite data directory (the default, one PC) or a PostgreSQL database "
                    "shared by several PCs (--store postgresql://USER@HOST:PORT/DB, or $PUCKAPP_STORE). "
                    "Passwords never go in the URL: use ~/.pgpass, PGPASSFILE or a libpq service file; "
                    "TLS options such as ?sslmode=require pass through.")
    sub = p.add_subparsers(dest="store_command", metavar="ACTION", required=True)
    i = sub.add_parser("init", help="create or migrate the store's schema",
                       description="Create the schema of a new store, or migrate an older one to this "
                                   "puckapp's version. --roles (PostgreSQL) also creates puckapp_staff "
                                   "(may write) and puckapp_reader (may only read).")
    add_data_argument(i)
    i.add_argument("--roles", action="store_true", help="create the puckapp_staff and puckapp_reader roles")
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=_init)
    s = sub.add_parser("status", help="engine, schema version and counts",
                       description="The store's engine, schema version and its counts of players, "
                                   "sessions, shots and captures.")
    add_data_argument(s)
    s.add_argument("--json", action="store_true",
                   help="one JSON object: engine, schema_version, players, sessions, shots, captures")
    s.set_defaults(func=_status)
    c = sub.add_parser("copy", help="copy an SQLite data directory into an empty PostgreSQL store",
                       description="Copy every player, session, shot, capture, profile and audit entry of "
                                   "the SQLite store in DIR into the PostgreSQL store at URL (created or "
                                   "migrated first), in one transaction; counts and every capture's sha256 "
                                   "are verified. A target that holds anything is refused.")
    c.add_argument("--from", dest="source", metavar="DIR", required=True, help="the SQLite data directory")
    c.add_argument("--to", metavar="URL", required=True, help="the PostgreSQL store")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=_copy)
