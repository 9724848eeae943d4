"""planner jobs: an index for a queued job's place in the queue

The job poll tells a queued search how many queued searches were submitted before it: one
COUNT over (status, created_at, id), read from this index alone instead of every queued row.

Revision ID: f3b8d2a61c07
Revises: e5a9c3f17d42
Create Date: 2026-12-15 07:30:00
"""

from collections.abc import Sequence

from alembic import op

revision: str = "f3b8d2a61c07"
down_revision: str | None = "e5a9c3f17d42"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_index("ix_planner_jobs_queue", "planner_jobs", ["status", "created_at", "id"])


def downgrade() -> None:
    op.drop_index("ix_planner_jobs_queue", table_name="planner_jobs")
