"""runs, experiments and workers record their plugins and versions; attempts their CPU

Revision ID: 0011
Revises: 0010

A run names the world it runs in and the versions of its world and learner (its learner is its
``algorithm``): ``runs.world``, ``runs.world_version``, ``runs.learner_version``. An experiment
keeps the plugins it started with (``experiments.plugins``: ``{"worlds": {name: version},
"learners": {name: version}}``), so the runs an extension adds run what the first ones ran. A
worker keeps what its last claim said it can run (``workers.plugins``, same shape) and its CPU
model (``workers.cpu``); a run keeps the CPU model of its latest attempt (``runs.cpu``, the
one its kept log was made on) and why that attempt did not resume (``runs.resume_note``).

Every row stored before this revision ran the paper's arm and one of its four learners, all at
version 1.0: the run columns are added ``NOT NULL`` with those defaults (``arm``, ``1.0``,
``1.0``), which name every existing run's world and versions in the same statement; each
experiment's ``plugins`` (nullable, without a default, so an insert naming only older columns
still works) is filled from its ``algorithms``. Only ``ADD COLUMN`` and ``UPDATE``:
no table is rebuilt on SQLite, so foreign keys (and their ``ON DELETE CASCADE``) are untouched,
and the upgrade is the same on SQLite and PostgreSQL.

``downgrade`` drops the columns (SQLite's ``DROP COLUMN``: none is indexed or a key): revision
0010's schema, every row kept.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0011"
down_revision: str | None = "0010"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

FIRST_WORLD = "arm"
FIRST_VERSION = "1.0"  # the arm's and the four learners' version when plugins were introduced


def upgrade() -> None:
    op.add_column(
        "runs", sa.Column("world", sa.String(64), nullable=False, server_default=FIRST_WORLD)
    )
    for name in ("world_version", "learner_version"):
        op.add_column(
            "runs", sa.Column(name, sa.String(32), nullable=False, server_default=FIRST_VERSION)
        )
    op.add_column("runs", sa.Column("cpu", sa.String(200), nullable=True))
    op.add_column("runs", sa.Column("resume_note", sa.Text(), nullable=True))
    op.add_column("experiments", sa.Column("plugins", sa.JSON(), nullable=True))
    op.add_column("workers", sa.Column("plugins", sa.JSON(), nullable=True))
    op.add_column("workers", sa.Column("cpu", sa.String(200), nullable=True))

    experiments = sa.table(
        "experiments",
        sa.column("id", sa.Integer()),
        sa.column("algorithms", sa.JSON()),
        sa.column("plugins", sa.JSON()),
    )
    conn = op.get_bind()
    for exp_id, algorithms in conn.execute(sa.select(experiments.c.id, experiments.c.algorithms)):
        plugins = {
            "worlds": {FIRST_WORLD: FIRST_VERSION},
            "learners": {a: FIRST_VERSION for a in algorithms or []},
        }
        conn.execute(experiments.update().where(experiments.c.id == exp_id).values(plugins=plugins))


def downgrade() -> None:
    for table, name in (
        ("workers", "cpu"),
        ("workers", "plugins"),
        ("experiments", "plugins"),
        ("runs", "resume_note"),
        ("runs", "cpu"),
        ("runs", "learner_version"),
        ("runs", "world_version"),
        ("runs", "world"),
    ):
        op.drop_column(table, name)
