"""sessions: phase start, end reason, comprehension check, pilot flag

Per-phase deadlines count from `phase_started_at`; `end_reason` says why an abandoned session
ended (and so which completion code it is shown); pilot sessions are an experimenter's
preview that takes no slot.

Revision ID: c4f2e81a9b3d
Revises: b7d1c0a4e2f9
Create Date: 2026-12-15 04:40:00
"""

from collections.abc import Sequence

import natprog.db.models
import sqlalchemy as sa
from alembic import op

revision: str = "c4f2e81a9b3d"
down_revision: str | None = "b7d1c0a4e2f9"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("sessions") as batch:
        batch.add_column(
            sa.Column(
                "phase_started_at",
                natprog.db.models.UTCDateTime(timezone=True),
                nullable=True,
            )
        )
        batch.add_column(sa.Column("end_reason", sa.String(length=32), nullable=True))
        batch.add_column(
            sa.Column(
                "comprehension_attempts",
                sa.Integer(),
                nullable=False,
                server_default="0",
            )
        )
        batch.add_column(
            sa.Column(
                "comprehension_passed",
                sa.Boolean(),
                nullable=False,
                server_default=sa.false(),
            )
        )
        batch.add_column(
            sa.Column("pilot", sa.Boolean(), nullable=False, server_default=sa.false())
        )
        batch.create_index("ix_sessions_pilot", ["pilot"])


def downgrade() -> None:
    with op.batch_alter_table("sessions") as batch:
        batch.drop_index("ix_sessions_pilot")
        batch.drop_column("pilot")
        batch.drop_column("comprehension_passed")
        batch.drop_column("comprehension_attempts")
        batch.drop_column("end_reason")
        batch.drop_column("phase_started_at")
