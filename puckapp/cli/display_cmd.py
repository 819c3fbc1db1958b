"""`puckapp display`: serve the players' screen (lane view, shot flight, coach's view) in the browser.

The store is opened read-only. The first line on stdout is the URL to open; on a bind that is not
loopback it carries the access token every request needs (`?token=...`). Runs until Ctrl+C.
"""

from __future__ import annotations

import argparse
import errno
import signal
import socket
import sys
from typing import Any

from puckapp.cli.store_cmds import add_data_argument, store_errors
from puckapp.errors import PuckappError


def _port(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= n <= 65535:
        raise argparse.ArgumentTypeError(f"port must be 0..65535 (0: any free port), got {n}")
    return n


def _bind(host: str, port: int) -> socket.socket:
    """A listening socket on host:port, or a one-line PuckappError (port in use, unknown address)."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise PuckappError(f"--host {host}: not an address of this machine ({exc.strerror})") from None
    family, kind, proto, _, addr = infos[0]
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(addr)
        sock.listen(128)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise PuckappError(f"--port {port}: already in use on {host} (choose another, or 0 for any free port)") from None
        raise PuckappError(f"--host {host} --port {port}: cannot listen there: {exc.strerror or exc}") from None
    sock.set_inheritable(True)
    return sock


@store_errors
def _display(args: argparse.Namespace) -> int:
    import uvicorn

    from puckapp.store import get_session, resolve_data_dir
    from puckapp.store.live import open_read_only
    from puckapp.web.app import create_app
    from puckapp.web.data import default_session_id
    from puckapp.web.security import new_token
    from puckapp.web.urls import display_url, is_local

    from puckapp.store.engine import store_target

    url = store_target(getattr(args, "store", None), args.data)   # a PostgreSQL store (--store, $PUCKAPP_STORE)
    data_dir = url if url is not None else resolve_data_dir(args.data)
    with open_read_only(data_dir) as store:       # check it opens, and that the session exists
        if args.session is not None:
            get_session(store, args.session)
            shown = args.session
        else:
            shown = default_session_id(store)
    local = is_local(args.host)
    token = None if local else new_token()
    sock = _bind(args.host, args.port)
    port = sock.getsockname()[1]
    app = create_app(data_dir, session_id=args.session, token=token, local=local)
    hub = app.app.state.hub

    class Server(uvicorn.Server):
        """uvicorn's server, stopping on SIGINT / SIGTERM with exit 0 (uvicorn re-raises the signal
        after its shutdown; `puckapp watch` and this command end normally on either)."""

        def handle_exit(self, sig: int, frame: Any) -> None:
            hub.closing = True        # open event streams end, so the server stops at once
            if self.should_exit and sig == signal.SIGINT:
                self.force_exit = True    # a second Ctrl+C: stop now
            self.should_exit = True

    config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="on",
                            timeout_graceful_shutdown=5, server_header=False)
    server = Server(config)
    # A signal between the URL being printed and uvicorn taking over stops it too (exit 0).
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, server.handle_exit)
    url = display_url(args.host, port, args.session, token)
    sys.stdout.write(url + "\n")
    sys.stdout.flush()
    what = f"session {args.session}" if args.session is not None else (
        f"the session of the newest shot (now {shown})" if shown is not None else "the first session stored")
    sys.stderr.write(f"puckapp display: serving {what} from {data_dir} (read-only) on {args.host}:{port}"
                     + ("" if local else "; every request needs the token in the URL above") + "; Ctrl+C stops\n")
    sys.stderr.flush()
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
    sys.stderr.write("puckapp display: stopped\n")
    return 0


def register(subparsers: Any) -> None:
    from puckapp.web.urls import DEFAULT_HOST, DEFAULT_PORT

    p = subparsers.add_parser(
        "display", help="serve the live shot display for the lane TV and the coach's tablet (browser)",
        description="Serve a read-only web app from the store: the lane view (/ or /session/ID: the newest "
                    "shot large, updated within a second of any process storing it), a shot's flight "
                    "(/shot/ID) and the coach's view (/player/ID), with a JSON API (/api/latest, "
                    "/api/events). Prints the URL to open. The default bind is 127.0.0.1 (this machine "
                    "only); any other --host makes an access token, printed in the URL, that every "
                    "request needs.")
    p.add_argument("--session", type=int, metavar="ID",
                   help="the session shown (default: the session of the newest shot, followed as shots come)")
    p.add_argument("--host", default=DEFAULT_HOST, metavar="ADDR",
                   help=f"address to listen on (default {DEFAULT_HOST}; e.g. 0.0.0.0 for the TV on the network)")
    p.add_argument("--port", type=_port, default=DEFAULT_PORT, metavar="N",
                   help=f"port to listen on (default {DEFAULT_PORT}; 0: any free port)")
    add_data_argument(p)
    p.set_defaults(func=_display)
