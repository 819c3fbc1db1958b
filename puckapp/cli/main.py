"""The `puckapp` command: a thin argparse shell that dispatches to one module per subcommand.

Start-up is lazy: `puckapp --version` imports nothing but the version, and a command imports only the
module that registers it (COMMANDS); --help, no command, or an unknown one registers them all.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from puckapp import __version__

# Each module defines register(subparsers) that adds its parser(s) with set_defaults(func=...).
COMMAND_MODULES: tuple[str, ...] = (
    "puckapp.cli.simulate",
    "puckapp.cli.analyze",
    "puckapp.cli.sensitivity",
    "puckapp.cli.bench",
    "puckapp.cli.store_cmds",
    "puckapp.cli.import_cmds",
    "puckapp.cli.report_cmd",
    "puckapp.cli.export_cmd",
    "puckapp.cli.demo",
    "puckapp.cli.fmu_cmd",
    "puckapp.cli.tui_cmd",
    "puckapp.cli.shot_cmds",
    "puckapp.cli.watch_cmd",
    "puckapp.cli.calibrate_cmd",
    "puckapp.cli.doctor",
    "puckapp.cli.store_admin",
    "puckapp.cli.display_cmd",
)

# Which module registers each top-level command, so that one command imports one module. A command
# missing here still works (all modules are registered then); tests/test_cli_startup.py keeps it true.
COMMANDS: dict[str, str] = {
    "simulate": "puckapp.cli.simulate", "analyze": "puckapp.cli.analyze",
    "sensitivity": "puckapp.cli.sensitivity", "bench": "puckapp.cli.bench",
    "player": "puckapp.cli.store_cmds", "session": "puckapp.cli.store_cmds",
    "import": "puckapp.cli.import_cmds", "rerun": "puckapp.cli.import_cmds",
    "report": "puckapp.cli.report_cmd", "export": "puckapp.cli.export_cmd", "demo": "puckapp.cli.demo",
    "fmu": "puckapp.cli.fmu_cmd", "tui": "puckapp.cli.tui_cmd", "shot": "puckapp.cli.shot_cmds",
    "audit": "puckapp.cli.shot_cmds", "watch": "puckapp.cli.watch_cmd",
    "calibrate": "puckapp.cli.calibrate_cmd", "profile": "puckapp.cli.calibrate_cmd",
    "validate": "puckapp.cli.calibrate_cmd", "study": "puckapp.cli.calibrate_cmd",
    "doctor": "puckapp.cli.doctor", "store": "puckapp.cli.store_admin", "display": "puckapp.cli.display_cmd",
}


DESCRIPTION = ("Ice-hockey shot accuracy from a short motion capture: extract the puck's launch state, "
               "fly it with a 6-DOF aerodynamic model to the target plane, and report where the shot "
               "went. With no command, opens the terminal UI.")


def _parser_class():
    import argparse

    class _Parser(argparse.ArgumentParser):
        """ArgumentParser whose errors are one line and exit code 2."""

        def error(self, message: str) -> None:  # type: ignore[override]
            from puckapp.display import printable

            sys.stderr.write(f"puckapp: error: {printable(message)}\n")
            raise SystemExit(2)

    return _Parser


def _command_of(args: Sequence[str]) -> str | None:
    """The command word of an argument list (after a global --data DIR), or None."""
    i = 0
    while i < len(args):
        a = args[i]
        if a == "--data":
            i += 2
        elif a.startswith("--data="):
            i += 1
        elif a.startswith("-"):
            return None
        else:
            return a
    return None


def build_parser(command: str | None = None):
    """The full parser, or with a known command only that command's module registered."""
    import importlib

    _Parser = _parser_class()
    parser = _Parser(prog="puckapp", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"puckapp {__version__}")
    parser.add_argument("--data", dest="global_data", metavar="DIR", default=None,
                        help="data directory for any command (also accepted after the command); "
                             "alone, opens the terminal UI on it")
    parser.add_argument("--store", dest="global_store", metavar="URL", default=None,
                        help="a PostgreSQL store, postgresql://USER@HOST:PORT/DB (libpq URI, no password: "
                             "use ~/.pgpass; also $PUCKAPP_STORE, and accepted after the command)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    module = COMMANDS.get(command) if command else None
    for name in (module,) if module in COMMAND_MODULES else COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    from puckapp.cli.common import bound_numeric_options

    bound_numeric_options(parser)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    from puckapp.display import printable

    sys.stderr.write(f"puckapp: warning: {printable(message)}\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; library warnings are silenced and puckapp's own are one line each."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list == ["--version"]:  # the fast path: nothing else to import
        sys.stdout.write(f"puckapp {__version__}\n")
        return 0
    import os
    import warnings

    from puckapp.errors import PuckappWarning

    with warnings.catch_warnings():
        if not os.environ.get("PUCKAPP_DEBUG"):
            warnings.simplefilter("ignore")
            warnings.simplefilter("default", PuckappWarning)
            warnings.showwarning = _show_warning
        return _main(args_list)


def _main(args_list: list[str]) -> int:
    import os

    from puckapp.display import printable
    from puckapp.errors import PuckappError

    parser = build_parser(_command_of(args_list) or ("tui" if not args_list else None))
    if not args_list:
        if "tui" in parser._subparsers._group_actions[0].choices:  # type: ignore[union-attr]
            args_list = ["tui"]
        else:
            parser.print_help()
            return 0
    try:
        args = parser.parse_args(args_list)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2), already printed
        return int(exc.code or 0)
    if args.global_data is not None:
        if args.command is None:  # `puckapp --data DIR` opens the TUI on that store
            return main(["tui", "--data", args.global_data])
        if getattr(args, "data", None) is None:  # `--data` after the command wins
            args.data = args.global_data
    if args.global_store is not None and args.command is None:  # `puckapp --store URL`: the TUI on it
        return main(["tui", "--store", args.global_store])
    if args.global_store is not None and getattr(args, "store", None) is None:  # `--store` after wins
        args.store = args.global_store
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except PuckappError as exc:
        sys.stderr.write(f"puckapp: error: {printable(exc)}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("puckapp: interrupted\n")
        return 130
    except BrokenPipeError:  # `puckapp audit | head`: the reader has gone; stop quietly, as a C tool would
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # so that the exit's flush has somewhere to go
        except (OSError, ValueError):
            pass
        return 141
    except Exception as exc:  # never a traceback for users; PUCKAPP_DEBUG=1 shows it
        if os.environ.get("PUCKAPP_DEBUG"):
            raise
        sys.stderr.write(f"puckapp: error: unexpected {type(exc).__name__}: {printable(exc)} "
                         f"(set PUCKAPP_DEBUG=1 for details)\n")
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
