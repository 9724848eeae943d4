"""planner jobs: owner and heartbeat

A job's holder (an API process, the Redis queue, an RQ worker) and when it last said it was
alive, so the jobs of a dead holder are failed within seconds instead of after 330 s.

Revision ID: b7d1c0a4e2f9
Revises: 2a9de4164f60
Create Date: 2026-12-15 04:30:00
"""

from collections.abc import Sequence

import natprog.db.models
import sqlalchemy as sa
from alembic import op

revision: str = "b7d1c0a4e2f9"
down_revision: str | None = "2a9de4164f60"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("planner_jobs") as batch:
        batch.add_column(sa.Column("owner", sa.String(length=128), nullable=True))
        batch.add_column(
            sa.Column(
                "heartbeat_at",
                natprog.db.models.UTCDateTime(timezone=True),
                nullable=True,
            )
        )
        batch.create_index("ix_planner_jobs_status", ["status"])


def downgrade() -> None:
    with op.batch_alter_table("planner_jobs") as batch:
        batch.drop_index("ix_planner_jobs_status")
        batch.drop_column("heartbeat_at")
        batch.drop_column("owner")
