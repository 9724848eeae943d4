"""experiments: a revision of the config, so API processes may cache the parsed config

Every request of a session used to read and validate its experiment's config (a few kB of
JSON through pydantic). Each process now keeps the parsed config keyed by (experiment id,
config_rev); the request reads config_rev with the session, in the same statement, and the
ORM adds one to it with every UPDATE of the experiment row, so an edit made through any
process is seen by every other at its next request.

Revision ID: a8c3e5f19d24
Revises: f3b8d2a61c07
Create Date: 2026-12-15 07:30:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "a8c3e5f19d24"
down_revision: str | None = "f3b8d2a61c07"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("experiments") as batch:
        batch.add_column(
            sa.Column("config_rev", sa.Integer(), nullable=False, server_default="0")
        )


def downgrade() -> None:
    with op.batch_alter_table("experiments") as batch:
        batch.drop_column("config_rev")
