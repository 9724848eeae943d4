"""What `GET /api/health` answers."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field


class JobCounts(BaseModel):
    queued: int | None
    running: int | None


class Health(BaseModel):
    status: Literal["ok", "degraded"]
    database: str = Field(description="`ok`, or `error: <exception type>`.")
    dialect: str
    workers: int
    jobs: JobCounts
