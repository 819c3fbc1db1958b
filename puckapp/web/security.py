"""The display's guard, in front of every request: read-only methods, the access token, safe headers.

- Only GET and HEAD are served (405 otherwise): the display never changes anything.
- With a token (any bind that is not loopback), a request needs it as `?token=...`, as the cookie
  set on the first visit with it, or as `Authorization: Bearer ...`; without it: 401 and no data.
- On a loopback bind the Host header must name this machine (a web page elsewhere cannot reach the
  display by pointing a DNS name at 127.0.0.1).
- Every response carries a Content-Security-Policy allowing only the display's own origin, and
  headers that stop sniffing, framing and referrers.
"""

from __future__ import annotations

import hmac
import secrets
from collections.abc import Awaitable, Callable, MutableMapping
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import parse_qs

COOKIE = "puckapp_display_token"
CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
       "connect-src 'self'; font-src 'self'; object-src 'none'; base-uri 'none'; form-action 'none'; "
       "frame-ancestors 'none'")
SAFE_HEADERS: tuple[tuple[bytes, bytes], ...] = (
    (b"content-security-policy", CSP.encode()),
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),
    (b"x-frame-options", b"DENY"),
    (b"cross-origin-resource-policy", b"same-origin"),
)
LOCAL_HOSTS = ("127.0.0.1", "localhost", "[::1]")

Scope = MutableMapping[str, Any]
ASGI = Callable[[Scope, Callable, Callable], Awaitable[None]]


def new_token() -> str:
    """A fresh access token (128 bits, URL-safe)."""
    return secrets.token_urlsafe(16)


def _same(given: str | None, token: str) -> bool:
    return given is not None and hmac.compare_digest(given.encode(), token.encode())


def _headers(scope: Scope) -> dict[str, str]:
    return {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}


def _host_ok(host_header: str) -> bool:
    name = host_header.rsplit(":", 1)[0] if not host_header.endswith("]") else host_header
    return name.lower() in LOCAL_HOSTS


async def _plain(send: Callable, status: int, text: str, extra: tuple = ()) -> None:
    body = text.encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"text/plain; charset=utf-8"),
                            (b"content-length", str(len(body)).encode()), (b"cache-control", b"no-store"),
                            *SAFE_HEADERS, *extra]})
    await send({"type": "http.response.body", "body": body})


class Guard:
    """ASGI middleware: the checks and headers above around the app."""

    def __init__(self, app: ASGI, *, token: str | None, local: bool) -> None:
        self.app, self.token, self.local = app, token, local

    async def __call__(self, scope: Scope, receive: Callable, send: Callable) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = _headers(scope)
        if scope.get("method") not in ("GET", "HEAD"):
            await _plain(send, 405, "405: the display is read-only (GET only)\n", ((b"allow", b"GET, HEAD"),))
            return
        if self.local and not _host_ok(headers.get("host", "")):
            await _plain(send, 403, "403: this display answers only to 127.0.0.1 or localhost\n")
            return
        set_cookie: bytes | None = None
        if self.token is not None:
            query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
            cookie = SimpleCookie()
            try:
                cookie.load(headers.get("cookie", ""))
            except Exception:  # a malformed cookie header is just no cookie
                cookie = SimpleCookie()
            bearer = headers.get("authorization", "")
            bearer = bearer[7:].strip() if bearer.lower().startswith("bearer ") else None
            from_query = (query.get("token") or [None])[0]
            from_cookie = cookie[COOKIE].value if COOKIE in cookie else None
            if _same(from_query, self.token):
                set_cookie = (f"{COOKIE}={self.token}; Path=/; HttpOnly; SameSite=Strict; Max-Age=86400").encode()
            elif not (_same(from_cookie, self.token) or _same(bearer, self.token)):
                await _plain(send, 401, "401: this display needs its access token: open the URL that "
                                        "`puckapp display` printed (it ends in ?token=...)\n")
                return

        async def send_with_headers(message: MutableMapping[str, Any]) -> None:
            if message["type"] == "http.response.start":
                own = {k for k, _ in SAFE_HEADERS}
                message["headers"] = [h for h in message.get("headers", []) if h[0].lower() not in own]
                message["headers"] += list(SAFE_HEADERS)
                if set_cookie is not None:
                    message["headers"].append((b"set-cookie", set_cookie))
            await send(message)

        await self.app(scope, receive, send_with_headers)
