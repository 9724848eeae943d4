"""What `GET /api/health` answers."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from natprog.api.responses.common import ResponseModel


class JobCounts(ResponseModel):
    queued: int | None
    running: int | None


class Health(ResponseModel):
    status: Literal["ok", "degraded"]
    database: str = Field(description="`ok`, or `error: <exception type>`.")
    dialect: str
    workers: int
    jobs: JobCounts
