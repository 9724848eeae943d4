"""Prolific: the published study, its submissions as last seen, and bonus payments

Revision ID: c4f1a7d2e8b3
Revises: c4f2e81a9b3d
Create Date: 2026-12-15 04:40:00
"""

from collections.abc import Sequence

import natprog.db.models
import sqlalchemy as sa
from alembic import op

revision: str = "c4f1a7d2e8b3"
down_revision: str | None = "c4f2e81a9b3d"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

Id = sa.BigInteger().with_variant(sa.Integer(), "sqlite")
When = natprog.db.models.UTCDateTime(timezone=True)


def upgrade() -> None:
    op.create_table(
        "prolific_studies",
        sa.Column("experiment_id", sa.String(length=32), nullable=False),
        sa.Column("study_id", sa.String(length=64), nullable=False),
        sa.Column("status", sa.String(length=24), nullable=False),
        sa.Column("places", sa.Integer(), nullable=False),
        sa.Column("subscription_id", sa.String(length=64), nullable=True),
        sa.Column("hook_secret", sa.String(length=256), nullable=True),
        sa.Column("created_at", When, nullable=False),
        sa.Column("synced_at", When, nullable=True),
        sa.ForeignKeyConstraint(
            ["experiment_id"],
            ["experiments.id"],
            name=op.f("fk_prolific_studies_experiment_id_experiments"),
        ),
        sa.PrimaryKeyConstraint("experiment_id", name=op.f("pk_prolific_studies")),
        sa.UniqueConstraint("study_id", name=op.f("uq_prolific_studies_study_id")),
    )
    op.create_table(
        "prolific_submissions",
        sa.Column("id", sa.String(length=64), nullable=False),
        sa.Column("experiment_id", sa.String(length=32), nullable=False),
        sa.Column("prolific_pid", sa.String(length=64), nullable=False),
        sa.Column("status", sa.String(length=24), nullable=False),
        sa.Column("excluded", sa.Boolean(), nullable=False),
        sa.Column("approved_at", When, nullable=True),
        sa.Column("updated_at", When, nullable=False),
        sa.ForeignKeyConstraint(
            ["experiment_id"],
            ["experiments.id"],
            name=op.f("fk_prolific_submissions_experiment_id_experiments"),
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_prolific_submissions")),
    )
    op.create_index(
        op.f("ix_prolific_submissions_experiment_id"),
        "prolific_submissions",
        ["experiment_id"],
        unique=False,
    )
    op.create_table(
        "bonus_payments",
        sa.Column("id", Id, autoincrement=True, nullable=False),
        sa.Column("experiment_id", sa.String(length=32), nullable=False),
        sa.Column("session_id", Id, nullable=False),
        sa.Column("prolific_pid", sa.String(length=64), nullable=False),
        sa.Column("amount_cents", sa.Integer(), nullable=False),
        sa.Column("currency", sa.String(length=3), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("bulk_id", sa.String(length=64), nullable=True),
        sa.Column("fees_cents", sa.Integer(), nullable=True),
        sa.Column("created_at", When, nullable=False),
        sa.Column("paid_at", When, nullable=True),
        sa.ForeignKeyConstraint(
            ["experiment_id"],
            ["experiments.id"],
            name=op.f("fk_bonus_payments_experiment_id_experiments"),
        ),
        sa.ForeignKeyConstraint(
            ["session_id"], ["sessions.id"], name=op.f("fk_bonus_payments_session_id_sessions")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_bonus_payments")),
        sa.UniqueConstraint("session_id", name=op.f("uq_bonus_payments_session_id")),
    )
    op.create_index(
        op.f("ix_bonus_payments_experiment_id"), "bonus_payments", ["experiment_id"], unique=False
    )


def downgrade() -> None:
    op.drop_index(op.f("ix_bonus_payments_experiment_id"), table_name="bonus_payments")
    op.drop_table("bonus_payments")
    op.drop_index(op.f("ix_prolific_submissions_experiment_id"), table_name="prolific_submissions")
    op.drop_table("prolific_submissions")
    op.drop_table("prolific_studies")
