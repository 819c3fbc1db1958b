"""`puckapp tui [--data DIR]`: the terminal UI for facility staff (also what `puckapp` alone opens)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from puckapp.store import ENV_DATA, resolve_data_dir


def _tui(args: argparse.Namespace) -> int:
    from puckapp.tui.app import PuckApp
    from puckapp.tui.core import Core

    from puckapp.store.engine import store_target

    url = store_target(getattr(args, "store", None), args.data)
    explicit = bool(args.data) or bool(os.environ.get(ENV_DATA, "").strip())
    core = Core.open(url or resolve_data_dir(args.data), create_parents=not explicit)  # PuckappError -> exit 2
    # Load the numerics before the UI starts: importing them later (the first density in a form,
    # the first import) stalls the event loop for a second or more, and keys typed meanwhile in a
    # terminal come out garbled.
    import puckapp.capture.analyze  # noqa: F401
    import puckapp.physics  # noqa: F401
    try:
        PuckApp(core, report_dir=Path(args.reports).expanduser() if args.reports else None).run()
    finally:
        core.close()
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("tui", help="open the terminal UI (the default with no command)",
                              description="Players, sessions, import, watch mode, shots and reports "
                                          "in a terminal UI.")
    p.add_argument("--data", metavar="DIR", default=None,
                   help=f"data directory (default: ${ENV_DATA} or the platform user data dir)")
    p.add_argument("--store", metavar="URL", default=None,
                   help="a PostgreSQL store postgresql://USER@HOST:PORT/DB (default $PUCKAPP_STORE)")
    p.add_argument("--reports", metavar="DIR", default=None,
                   help="folder for PDF reports (default: ./reports, as `puckapp report`)")
    p.set_defaults(func=_tui)
