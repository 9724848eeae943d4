"""`GET /api/health`: is the server up, can it reach its database, are its workers alive."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from sqlalchemy import text

from natprog.api.deps import ServicesDep
from natprog.api.responses.health import Health

router = APIRouter(tags=["health"])


@router.get("/api/health", response_model=Health)
def health(services: ServicesDep) -> dict[str, Any]:
    try:
        with services.engine.connect() as conn:
            conn.execute(text("SELECT 1"))
        database = "ok"
    except Exception as err:  # reported, not raised: a health check must always answer
        database = f"error: {type(err).__name__}"
    stats = services.runner.stats()
    return {
        "status": "ok" if database == "ok" else "degraded",
        "database": database,
        "dialect": services.engine.dialect.name,
        "workers": len(stats.get("workers") or []),
        "jobs": {"queued": stats.get("queued"), "running": stats.get("running")},
    }
