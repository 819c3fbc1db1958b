"""The display's address: default port, which binds are local, and the URL printed for people.

No web framework here, so the terminal UI can print the display's URL without importing Starlette.
"""

from __future__ import annotations

import ipaddress
import socket

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
LOCAL_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


def is_local(host: str) -> bool:
    """True when the bind address is reachable from this machine only (a loopback address)."""
    h = host.strip().strip("[]").lower()
    if h in LOCAL_NAMES:
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def reachable_host(host: str) -> str:
    """The host to print in the URL: the bind address itself, or for a wildcard bind (0.0.0.0, ::)
    this machine's address on its outgoing network (no packet is sent), else its host name."""
    h = host.strip().strip("[]")
    if h not in ("0.0.0.0", "::", ""):
        return host
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))      # TEST-NET-1: picks the route, sends nothing
            return s.getsockname()[0]
    except OSError:
        return socket.gethostname() or "127.0.0.1"


def display_url(host: str, port: int, session_id: int | None = None, token: str | None = None) -> str:
    """`http://HOST:PORT/session/ID` (or `http://HOST:PORT/` without a session), with `?token=...` when
    the display needs its access token."""
    h = reachable_host(host)
    if ":" in h and not h.startswith("["):
        h = f"[{h}]"
    path = f"/session/{int(session_id)}" if session_id is not None else "/"
    return f"http://{h}:{int(port)}{path}" + (f"?token={token}" if token else "")
