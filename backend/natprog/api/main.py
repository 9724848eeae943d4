"""The FastAPI application: routers, error handling, and the services' lifecycle."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match
from uvicorn.middleware.proxy_headers import ProxyHeadersMiddleware

from natprog.api import errors, metrics
from natprog.api.db_health import DatabaseState
from natprog.api.edge import Edge
from natprog.api.ratelimit import Limits
from natprog.api.responses.common import declare_body_refusals, declare_participant_auth
from natprog.api.routes import (
    admin,
    event_batch,
    health,
    job_stream,
    onboarding,
    participant,
    prolific,
    rehearsal,
)
from natprog.api.services import Services
from natprog.api.strict_json import SafeJSONResponse
from natprog.heap import freeze_startup_objects
from natprog.jobs import JobRunner
from natprog.logs import scrub_logs
from natprog.settings import Settings, get_settings


def create_app(settings: Settings | None = None, runner: JobRunner | None = None) -> FastAPI:
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        services = Services(settings, runner)
        app.state.database_state.watch(services.engine, services.sessions)
        # Before the background threads start: what they hold is theirs, not start-up's.
        freeze_startup_objects()
        services.start()
        app.state.services = services
        try:
            yield
        finally:
            services.stop()

    app = FastAPI(
        title="Natural Programming Studio",
        summary="Generational human–AI teaching studies: CraftLite with DP, DS and NP.",
        version="0.1.0",
        lifespan=lifespan,
        # Every answer encodes, even of values stored before bodies were checked.
        default_response_class=SafeJSONResponse,
    )

    scrub_logs()  # no Prolific IDs or pilot tokens in the log
    app.state.database_state = DatabaseState()
    app.state.limits = Limits(settings)
    errors.install(app)
    _complete_allow(app)

    # Body check, security headers, metrics and compression in one layer (api/edge.py): the
    # latency it records includes the refusals', the headers' and compression's work; it reads
    # the route the router matched from the scope afterwards.
    app.add_middleware(Edge)
    # The client's address from the trusted proxies' X-Forwarded-For, before anything reads
    # it (the admin-token limit counts per address). Here rather than in uvicorn's server
    # options, so every way the app is run (`natprog serve`, one process or several, tests)
    # trusts exactly `trusted_proxies`; `natprog serve` turns uvicorn's own copy off.
    app.add_middleware(ProxyHeadersMiddleware, trusted_hosts=settings.trusted_proxies)
    # The participant's routers first, the page's most frequent request (an event batch)
    # first of all: the router tries routers and routes in order (docs/decisions.md D13).
    app.include_router(event_batch.router)
    app.include_router(participant.router)
    app.include_router(job_stream.router)
    app.include_router(health.router)
    app.include_router(admin.router)
    app.include_router(onboarding.router)
    app.include_router(rehearsal.admin)
    app.include_router(prolific.admin)
    app.include_router(prolific.hooks)
    app.include_router(metrics.router)
    _mount_frontend(app, settings.resolved_frontend_dir())

    def openapi() -> dict[str, Any]:
        """FastAPI's schema plus what middleware answers (the body check's 413/415) and the
        participant's auth scheme, which no dependency declares (`PARTICIPANT_AUTH`)."""
        if app.openapi_schema is None:
            declare_participant_auth(declare_body_refusals(FastAPI.openapi(app)))
        return app.openapi_schema or {}

    app.openapi = openapi  # type: ignore[method-assign]  # FastAPI's documented way
    return app


CATCH_ALL = "/{path:path}"  # the web app's route: every GET no other route answers


def _wrong_method(path: str, method: str, allowed: list[str]) -> JSONResponse:
    return JSONResponse(
        {"detail": f"{path} does not answer {method}: use {', '.join(allowed)}"},
        status_code=405,
        headers={"Allow": ", ".join(allowed)},
    )


def _complete_allow(app: FastAPI) -> None:
    """Starlette's 405 lists only the methods of the first route that matches the path
    (GET /api/admin/experiments and POST /api/admin/experiments are two routes): Allow
    lists every method the path answers instead. Other HTTP errors are FastAPI's."""

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, err: StarletteHTTPException) -> Response:
        if err.status_code == 405:
            allowed = _methods_for(app, request.url.path)
            if allowed:
                return _wrong_method(request.url.path, request.method, allowed)
        return await http_exception_handler(request, err)


def _methods_for(app: FastAPI, path: str) -> list[str]:
    """The methods the app's other routes answer at `path`, sorted. This catch-all GET route
    is matched before Starlette can answer 405 for a path that exists only for other
    methods (the POST-only /api/session/* routes), so it answers that itself; the router
    is asked, method by method, which of its routes fully match."""
    methods = []
    for method in ("DELETE", "GET", "PATCH", "POST", "PUT"):
        scope: dict[str, Any] = {
            "type": "http",
            "path": path,
            "method": method,
            "root_path": "",
            "headers": [],
        }
        for route in app.router.routes:
            if getattr(route, "path", None) == CATCH_ALL:
                continue
            if route.matches(scope)[0] == Match.FULL:
                methods.append(method)
                break
    return methods


def _mount_frontend(app: FastAPI, root: Path) -> None:
    """Serve the built participant app and console on the same origin, when it is built."""

    @app.get(CATCH_ALL, include_in_schema=False, response_model=None)
    async def frontend(path: str) -> Response:
        if path.startswith("api/"):
            allowed = _methods_for(app, f"/{path}")
            if allowed:  # a route other methods reach: this GET is the wrong method
                return _wrong_method(f"/{path}", "GET", allowed)
            return JSONResponse({"detail": f"no API route /{path}"}, status_code=404)
        try:
            file = (root / path).resolve()
            found = bool(path) and root in file.parents and file.is_file()
        except (ValueError, OSError):  # a NUL byte or an over-long name: no such file
            found = False
        if found:
            # Vite names built assets by their content hash: they can be cached for good.
            immutable = path.startswith("assets/")
            headers = (
                {"Cache-Control": "public, max-age=31536000, immutable"} if immutable else None
            )
            return FileResponse(file, headers=headers)
        index = root / "index.html"
        if index.is_file():
            return FileResponse(index)
        return HTMLResponse(
            "<h1>Natural Programming Studio</h1><p>The API is running (see "
            "<a href='/docs'>/docs</a>); the web app has not been built.</p>",
            status_code=200,
        )
