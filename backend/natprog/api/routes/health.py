"""`GET /api/health` (is the server up, is its database taking writes, are its workers alive)
and `GET /api/ready` (may it be sent participants: database and, when enabled, the
embedding model ready)."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, Request, Response
from pydantic import BaseModel, Field
from sqlalchemy import text

from natprog.api.db_health import sqlite_problem
from natprog.api.deps import ServicesDep
from natprog.api.responses.health import Health, JobCounts

router = APIRouter(tags=["health"])


def database_status(request: Request, services: ServicesDep) -> str:
    """`ok`, or why not: unreachable, or writes failing (disk full, locked, at its limit)."""
    try:
        # The read engine: on SQLite it does not wait for the write lock, so health answers
        # at once even while a long write runs.
        with services.read_engine.connect() as conn:
            conn.execute(text("SELECT 1"))
            conn.rollback()
        if services.engine.dialect.name == "sqlite":
            problem = sqlite_problem(services.read_engine)
            if problem:
                return problem
    except Exception as err:  # reported, not raised: a health check must always answer
        return f"error: {type(err).__name__}"
    return request.app.state.database_state.problem() or "ok"


def queue_status(stats: dict[str, Any]) -> Literal["local", "ok", "down"]:
    """`local` (the API's own pool), `ok` (the Redis queue answers) or `down` (it does not:
    searches cannot be queued). The runner's error text is for the log, not this public
    answer: it names the queue's address."""
    if stats.get("queue") != "redis":
        return "local"
    return "down" if stats.get("error") else "ok"


@router.get(
    "/api/health",
    response_model=Health,
    responses={
        503: {"model": Health, "description": "The database is failing or the queue is down."}
    },
)
def health(request: Request, response: Response, services: ServicesDep) -> Health:
    database = database_status(request, services)
    stats = services.runner.stats()
    queue = queue_status(stats)
    healthy = database == "ok" and queue != "down"
    if not healthy:
        response.status_code = 503
    return Health(
        status="ok" if healthy else "degraded",
        database=database,
        queue=queue,
        dialect=services.engine.dialect.name,
        workers=len(stats.get("workers") or []),
        jobs=JobCounts(queued=stats.get("queued"), running=stats.get("running")),
    )


class Ready(BaseModel):
    ready: bool
    database: str = Field(description="`ok`, or why the database cannot take writes.")
    embeddings: str = Field(description="`ok`, `loading`, or `disabled`.")


def embeddings_status(services: ServicesDep) -> str:
    if not services.settings.embeddings:
        return "disabled"
    from natprog.embeddings import default_embedder

    return "ok" if default_embedder().loaded else "loading"


@router.get(
    "/api/ready",
    response_model=Ready,
    responses={503: {"model": Ready, "description": "Not ready yet, or the database failing."}},
)
def ready(request: Request, response: Response, services: ServicesDep) -> Ready:
    """For a load balancer or a launch script: 200 once participants can be served in full
    (the database takes writes; the embedding model, when enabled, is loaded), else 503."""
    database = database_status(request, services)
    embeddings = embeddings_status(services)
    is_ready = database == "ok" and embeddings in ("ok", "disabled")
    if not is_ready:
        response.status_code = 503
    return Ready(ready=is_ready, database=database, embeddings=embeddings)
