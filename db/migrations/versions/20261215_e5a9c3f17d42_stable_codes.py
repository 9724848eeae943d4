"""Store the completion codes that configs created before they existed lack

Configs stored before declined_code, timed_out_code and screened_out_code were added read
back without them. Each missing code is written once, derived from the config's completion
code (the same value `ExperimentConfig` derives on read, so a code already shown to a
participant does not change); a config without any completion code gets random codes.

Revision ID: e5a9c3f17d42
Revises: c4f1a7d2e8b3
Create Date: 2026-12-15 05:30:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from natprog.study.config import fill_missing_codes, new_code

revision: str = "e5a9c3f17d42"
down_revision: str | None = "c4f1a7d2e8b3"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

experiments = sa.table(
    "experiments", sa.column("id", sa.String(32)), sa.column("config", sa.JSON())
)


def upgrade() -> None:
    conn = op.get_bind()
    for experiment_id, config in conn.execute(
        sa.select(experiments.c.id, experiments.c.config)
    ):
        if not isinstance(config, dict):
            continue
        filled = dict(config)
        if not isinstance(filled.get("completion_code"), str):
            filled["completion_code"] = new_code()
        filled = fill_missing_codes(filled)
        if filled != config:
            conn.execute(
                experiments.update()
                .where(experiments.c.id == experiment_id)
                .values(config=filled)
            )


def downgrade() -> None:
    """Nothing to undo: the stored codes are valid config fields."""
