"""experiments record their design: which cells their grid has

Revision ID: 0012
Revises: 0011

An experiment's grid is either every combination of its paths' values (``grid``) or each value
varied alone from the first values (``one-at-a-time``; ``worker.grid.Design``, docs/grids.md).
Extending an experiment plans its cells again in its own design, so the design is stored:
``experiments.design``.

Every experiment stored before this revision is a product grid: the column is added
``NOT NULL`` with the default ``grid``, which names every existing row's design in the same
statement (and an insert naming only older columns still works). Only ``ADD COLUMN``: no table
is rebuilt on SQLite, so foreign keys (and their ``ON DELETE CASCADE``) are untouched, and the
upgrade is the same on SQLite and PostgreSQL.

``downgrade`` drops the column (SQLite's ``DROP COLUMN``: it is neither indexed nor a key):
revision 0011's schema, every row kept. An experiment stored one at a time would then read as
a product grid, so the downgrade refuses while one is stored.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0012"
down_revision: str | None = "0011"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

FIRST_DESIGN = "grid"  # what every experiment was before designs were introduced


def upgrade() -> None:
    op.add_column(
        "experiments",
        sa.Column("design", sa.String(32), nullable=False, server_default=FIRST_DESIGN),
    )


def downgrade() -> None:
    experiments = sa.table("experiments", sa.column("id"), sa.column("design"))
    other = op.get_bind().execute(
        sa.select(experiments.c.id).where(experiments.c.design != FIRST_DESIGN).limit(1)
    )
    found = other.scalar()
    if found is not None:
        raise RuntimeError(
            f"experiment {found} is not a product grid ({FIRST_DESIGN!r}): revision 0011 cannot "
            "store its design; delete it (or its runs' experiment) before downgrading"
        )
    op.drop_column("experiments", "design")
