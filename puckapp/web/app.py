"""The display's web app (Starlette): pages, their JSON API and the event stream, all read-only.

Pages are static HTML shells (puckapp/web/static) whose own JavaScript fetches the JSON and draws
SVG; names are set as text nodes, never as markup. Routes:
  /, /session/ID   lane view (TV)          /shot/ID     the shot's flight (side and top views)
  /player/ID       coach's view (tablet)   /static/...  the app's files, nothing else
  /api/latest?session=ID, /api/lane?session=ID, /api/shot/ID, /api/player/ID?session=ID,
  /api/events?session=ID (Server-Sent Events: new, changed and deleted shots)
"""

from __future__ import annotations

import asyncio
import importlib
import json
import math
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from puckapp.errors import PuckappError
from puckapp.web import data
from puckapp.web.live import Hub, Reader
from puckapp.web.security import Guard

STATIC_DIR = Path(__file__).resolve().parent / "static"
HEARTBEAT_S = 15.0
WAKE_S = 0.5          # an event stream looks this often whether the server is stopping


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


class StrictJSON(JSONResponse):
    """JSON with NaN / inf as null (strict JSON every client can parse), never cached."""

    def __init__(self, content: Any, status_code: int = 200) -> None:
        super().__init__(content, status_code, headers={"cache-control": "no-store"})

    def render(self, content: Any) -> bytes:
        return json.dumps(_clean(content), ensure_ascii=False, allow_nan=False, separators=(",", ":")).encode()


def _error(status: int, message: str) -> StrictJSON:
    return StrictJSON({"error": message}, status)


def _int_param(request: Request, name: str, default: int | None) -> int | None:
    raw = request.query_params.get(name)
    if raw is None or raw == "":
        return default
    try:
        value = int(raw)
    except ValueError:
        raise PuckappError(f"{name} must be a whole number, got {raw[:40]!r}") from None
    if value < 1:
        raise PuckappError(f"{name} must be 1 or more, got {value}")
    return value


def create_app(data_dir: str | Path, *, session_id: int | None = None, token: str | None = None,
               local: bool = True, poll_s: float | None = None) -> Starlette:
    """The display app over the store in data_dir (opened read-only). session_id: what `/` and the API
    show when a request names no session (None: the session of the newest shot). token: required by
    every request when set. local: the bind is loopback (the Host header must say so)."""
    reader = Reader(Path(data_dir))
    hub = Hub(reader) if poll_s is None else Hub(reader, poll_s)

    async def call(fn, *args):
        try:
            return await asyncio.to_thread(reader.run, fn, *args)
        except data.NotFound as exc:
            return _error(404, str(exc))
        except PuckappError as exc:
            return _error(400, str(exc))

    def session_of(request: Request) -> int | None:
        return _int_param(request, "session", session_id)

    async def api(request: Request, fn, *args) -> Response:
        try:
            extra = [session_of(request)] if fn in (data.latest, data.lane, data.player_view) else []
        except PuckappError as exc:
            return _error(400, str(exc))
        result = await call(fn, *args, *extra)
        return result if isinstance(result, Response) else StrictJSON(result)

    async def api_latest(request: Request) -> Response:
        return await api(request, data.latest)

    async def api_lane(request: Request) -> Response:
        resp = await api(request, data.lane)
        return resp

    async def api_shot(request: Request) -> Response:
        return await api(request, data.shot_detail, request.path_params["shot_id"])

    async def api_player(request: Request) -> Response:
        return await api(request, data.player_view, request.path_params["player_id"])

    async def api_events(request: Request) -> Response:
        try:
            want = session_of(request)
        except PuckappError as exc:
            return _error(400, str(exc))
        start = hub.revision

        async def stream():
            revision = start
            yield f"retry: 1000\nevent: hello\ndata: {json.dumps({'revision': revision})}\n\n"
            quiet = 0.0
            while not hub.closing:
                changes = await hub.wait(revision, WAKE_S)
                if not changes:
                    quiet += WAKE_S
                    if quiet >= HEARTBEAT_S:
                        quiet = 0.0
                        yield ": keep-alive\n\n"
                    continue
                quiet = 0.0
                revision = max(c.revision for c in changes)
                for c in changes:
                    if want is not None and c.session_id != want:
                        continue
                    msg: dict[str, Any] = {"revision": c.revision, "change": c.change, "shot_id": c.shot_id,
                                           "session_id": c.session_id, "shot": None}
                    if c.change != "deleted":
                        got = await asyncio.to_thread(reader.run, _summary_or_none, c.shot_id)
                        if got is None:
                            continue
                        msg["shot"] = got
                    text = json.dumps(_clean(msg), ensure_ascii=False, allow_nan=False)
                    yield f"id: {c.revision}\nevent: shot\ndata: {text}\n\n"

        return StreamingResponse(stream(), media_type="text/event-stream",
                                 headers={"cache-control": "no-store", "x-accel-buffering": "no"})

    def page(name: str):
        async def endpoint(request: Request) -> Response:
            return FileResponse(STATIC_DIR / name, media_type="text/html; charset=utf-8",
                                headers={"cache-control": "no-store"})
        return endpoint

    async def not_found(request: Request, exc: Exception) -> Response:
        if request.url.path.startswith("/api/"):
            return _error(404, "no such API path")
        return Response("404: not found\n", 404, media_type="text/plain; charset=utf-8")

    @asynccontextmanager
    async def lifespan(app: Starlette):
        await hub.start()
        # The coach's view reads the report's functions, whose first import (ReportLab) takes a second
        # or two: done now in the background, so the first tablet to ask does not wait for it.
        warm = asyncio.create_task(asyncio.to_thread(importlib.import_module, "puckapp.report.build"))
        try:
            yield
        finally:
            warm.cancel()
            await hub.stop()
            reader.close()

    routes = [
        Route("/", page("lane.html")),
        Route("/session/{session_id:int}", page("lane.html")),
        Route("/shot/{shot_id:int}", page("shot.html")),
        Route("/player/{player_id:int}", page("player.html")),
        Route("/api/latest", api_latest),
        Route("/api/lane", api_lane),
        Route("/api/shot/{shot_id:int}", api_shot),
        Route("/api/player/{player_id:int}", api_player),
        Route("/api/events", api_events),
        Mount("/static", app=StaticFiles(directory=STATIC_DIR, follow_symlink=False), name="static"),
    ]
    app = Starlette(routes=routes, lifespan=lifespan, exception_handlers={404: not_found})
    app.state.hub, app.state.reader = hub, reader
    return Guard(app, token=token, local=local)  # type: ignore[return-value]


def _summary_or_none(store, shot_id: int) -> dict[str, Any] | None:
    from puckapp.store import get_session, get_shot

    try:
        shot = get_shot(store, shot_id)
        return data.shot_summary(shot, get_session(store, shot.session_id))
    except PuckappError:
        return None
