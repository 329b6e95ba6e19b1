"""ids are never reused: runs, experiments and tokens get SQLite's AUTOINCREMENT

Revision ID: 0009
Revises: 0008

Without ``AUTOINCREMENT`` SQLite gives a new row the largest id + 1: deleting the newest run (or
experiment, or token) hands its id to the next one, and every bookmark, compare link,
``impb export ID`` and notebook naming the deleted one names the new one without a word. With
it, SQLite keeps the largest id it ever handed out in ``sqlite_sequence`` and never goes below
it, across deletes and restarts. The tables whose ids a user sees or links to get it: ``runs``,
``experiments`` and ``tokens`` (listed and revoked by id). ``login_codes`` does not: a code is
found by its hash and its id is never shown; the other tables are keyed by a run's id or a
worker's name and have no id of their own.

SQLite cannot add ``AUTOINCREMENT`` to a table: each of the three is rebuilt (Alembic's batch
"recreate": create the new table, copy every row with its id, drop the old table, rename the
new one; https://www.sqlite.org/lang_altertable.html, the "12 steps"). Indexes, constraints
and their names come over as they are; the primary key becomes the column's own (``id INTEGER
NOT NULL PRIMARY KEY AUTOINCREMENT``, as SQLAlchemy writes the models' tables), which has no
name. The rebuild needs foreign-key enforcement off: dropping ``runs`` with it on would delete
every episode chunk, result, log and checkpoint through their ``ON DELETE CASCADE``, and
dropping ``experiments`` every run of an experiment. ``migrations/env.py`` turns it off around
the migrations (outside their transaction, where SQLite honours the pragma) and on again after;
this revision refuses to run while it is on, and before its work is committed checks with
``PRAGMA foreign_key_check`` that no reference dangles that did not dangle before. Each table's
``sqlite_sequence`` entry is then set to its largest id, so the next id is above every id
stored. (An id deleted before this upgrade, above every id still stored, can be handed out once
more: nothing recorded it.)

On PostgreSQL this revision changes nothing: an id comes from the column's sequence, which
never hands a value back, not even a rolled-back insert's.

``downgrade`` rebuilds the three tables without ``AUTOINCREMENT``, with the same care (their
``sqlite_sequence`` entries go with the old tables): revision 0008's schema, every row kept.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0009"
down_revision: str | None = "0008"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

TABLES = ("experiments", "runs", "tokens")


def _overrides(name: str) -> tuple[sa.Column[str], ...]:
    """Columns whose reflected form would come back changed: a reflected empty-string default
    is wrapped as an expression (``DEFAULT ('')``); the models' is ``DEFAULT ''``."""
    if name in ("experiments", "runs"):
        return (sa.Column("notes", sa.Text(), server_default="", nullable=False),)
    return ()


def _violations(conn: sa.Connection) -> set[tuple[object, ...]]:
    return {tuple(row) for row in conn.exec_driver_sql("PRAGMA foreign_key_check")}


def _rebuild(autoincrement: bool) -> None:
    """Rebuild ``TABLES`` with or without ``AUTOINCREMENT``, every row and id kept."""
    conn = op.get_bind()
    if conn.exec_driver_sql("PRAGMA foreign_keys").scalar():
        raise RuntimeError(
            "revision 0009 rebuilds the runs, experiments and tokens tables, which with SQLite's "
            "foreign keys on would delete every run's stored data: run it through `impb db "
            "upgrade` (or migrations/env.py with a connection outside a transaction), which "
            "turns them off for the migrations"
        )
    before = _violations(conn)
    for name in TABLES:
        with op.batch_alter_table(
            name,
            recreate="always",
            reflect_args=_overrides(name),
            table_kwargs={"sqlite_autoincrement": autoincrement},
        ):
            pass
    dangling = _violations(conn) - before
    if dangling:
        raise RuntimeError(
            f"revision 0009's rebuild left references dangling (table, rowid, parent, fk): "
            f"{sorted(dangling, key=repr)[:10]}; nothing was changed"
        )


def upgrade() -> None:
    if op.get_bind().dialect.name != "sqlite":
        return
    _rebuild(autoincrement=True)
    conn = op.get_bind()
    for name in TABLES:
        conn.execute(sa.text("DELETE FROM sqlite_sequence WHERE name = :name"), {"name": name})
        conn.execute(
            sa.text(
                f"INSERT INTO sqlite_sequence (name, seq) SELECT :name, COALESCE(MAX(id), 0) "
                f"FROM {name}"
            ),
            {"name": name},
        )


def downgrade() -> None:
    if op.get_bind().dialect.name != "sqlite":
        return
    _rebuild(autoincrement=False)
