"""runs: resume_from (the log prefix a new attempt keeps) and live_curves (curves while running)

Revision ID: 0002
Revises: 0001
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("runs") as batch:
        batch.add_column(sa.Column("resume_from", sa.Integer(), server_default="0", nullable=False))
        batch.add_column(sa.Column("live_curves", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("runs") as batch:
        batch.drop_column("live_curves")
        batch.drop_column("resume_from")
