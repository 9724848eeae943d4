"""The FastAPI application: routers, error handling, and the services' lifecycle."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response

from natprog.api.routes import admin, flow, health, participant, prolific
from natprog.api.services import Services
from natprog.jobs import JobRunner
from natprog.settings import Settings, get_settings
from natprog.study.errors import StudyError

FRONTEND = Path(__file__).resolve().parents[3] / "frontend" / "dist"


def _location(loc: tuple) -> str:
    parts = [str(p) for p in loc if p not in ("body", "query", "path", "header")]
    return ".".join(parts) or "request"


def create_app(settings: Settings | None = None, runner: JobRunner | None = None) -> FastAPI:
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        services = Services(settings, runner)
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
    )

    @app.exception_handler(StudyError)
    async def study_error(_: Request, err: StudyError) -> JSONResponse:
        body = (
            {"detail": err.message}
            if err.code is None
            else {"detail": err.message, "code": err.code}
        )
        return JSONResponse(body, status_code=err.status)

    @app.exception_handler(RequestValidationError)
    async def invalid_request(_: Request, err: RequestValidationError) -> JSONResponse:
        """One readable sentence per problem, e.g. "hint: String should have at most 500
        characters", instead of pydantic's nested structure."""
        problems = [f"{_location(e['loc'])}: {e['msg']}" for e in err.errors()]
        return JSONResponse(
            {"detail": "; ".join(problems), "errors": err.errors()}, status_code=422
        )

    # Compress responses: the Blockly bundle is ~1 MB raw, ~0.3 MB gzipped.
    app.add_middleware(GZipMiddleware, minimum_size=1024)
    app.include_router(health.router)
    app.include_router(participant.router)
    app.include_router(admin.router)
    app.include_router(flow.participant)
    app.include_router(flow.admin)
    app.include_router(prolific.admin)
    app.include_router(prolific.hooks)
    _mount_frontend(app)
    return app


def _mount_frontend(app: FastAPI) -> None:
    """Serve the built participant app and console on the same origin, when it is built."""

    @app.get("/{path:path}", include_in_schema=False, response_model=None)
    async def frontend(path: str) -> Response:
        if path.startswith("api/"):
            return JSONResponse({"detail": f"no API route /{path}"}, status_code=404)
        file = (FRONTEND / path).resolve()
        if path and FRONTEND in file.parents and file.is_file():
            # Vite names built assets by their content hash: they can be cached for good.
            immutable = path.startswith("assets/")
            headers = (
                {"Cache-Control": "public, max-age=31536000, immutable"} if immutable else None
            )
            return FileResponse(file, headers=headers)
        index = FRONTEND / "index.html"
        if index.is_file():
            return FileResponse(index)
        return HTMLResponse(
            "<h1>Natural Programming Studio</h1><p>The API is running (see "
            "<a href='/docs'>/docs</a>); the web app has not been built.</p>",
            status_code=200,
        )
