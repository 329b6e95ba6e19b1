"""a run's lease is bound to the token that claimed it (runs.lease_token_id)

Revision ID: 0010
Revises: 0009

One nullable column, added in place (``ADD COLUMN``, no table rebuild on SQLite). A run leased
before it has no token recorded: its lease stays usable from any token (bound to its worker
name alone) until it ends, so no running attempt is lost to the upgrade.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0010"
down_revision: str | None = "0009"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column("runs", sa.Column("lease_token_id", sa.Integer(), nullable=True))


def downgrade() -> None:
    op.drop_column("runs", "lease_token_id")
