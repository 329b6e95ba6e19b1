"""runs' states beside their checkpoints (a resume restores instead of replaying)

Revision ID: 0013
Revises: 0012

A checkpoint (``run_checkpoints``) names the run's state by digest and size; the state itself
(``worker.state_container``, under 1 KB an iteration: ~19 MB at 25,000 iterations, ~750 MB at
1,000,000) is stored in pieces in ``run_state_chunks``, written as the upload arrives and read
back one piece at a time (``server.stores.run_states``). A new table only: nothing stored before
is touched, and a checkpoint stored before names no state (its resume replays the log).

``downgrade`` drops the table: revision 0012's schema, whose checkpoints still resume (by
replay).
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0013"
down_revision: str | None = "0012"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "run_state_chunks",
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("seq", sa.Integer(), nullable=False),
        sa.Column("data", sa.LargeBinary(), nullable=False),
        sa.ForeignKeyConstraint(
            ["run_id"],
            ["runs.id"],
            name=op.f("fk_run_state_chunks_run_id_runs"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("run_id", "sha256", "seq", name=op.f("pk_run_state_chunks")),
    )


def downgrade() -> None:
    op.drop_table("run_state_chunks")
