"""stored settings name their progress measure (learner.progress) and analysis readings

Revision ID: 0008
Revises: 0007

The learner setting ``progress`` (docs/progress.md) defaults to ``sgim-acts``; a run whose
stored settings lack the key ran ``memory``, the one measure revision 0007's code has. This
migration writes that into the stored settings JSON of every run and every experiment (whose
shared settings seed the runs an extension adds) whose ``learner`` section lacks the key,
instead of a rule keyed on the recorded package version:

- every reader then sees what the run ran -- the run list's filters (``learner.progress`` is a
  JSON path of ``runs.settings``), the run and experiment pages, the comparisons, the workers
  that claim a queued old run, an extension of an old experiment -- with no reader having to
  know the rule, and a new reader cannot forget it;
- a version rule has nothing to key on: ``package_version`` (the server's at creation) is not
  bumped with every change of results, so runs with and without the key carry the same one, and
  the rule would have to be applied at every read for ever;
- rewriting is safe: the JSON held a ``RunSettings`` (or a sweep's shared part) dumped in full,
  and adding the measure it ran leaves its meaning unchanged; a queued or interrupted old run
  then runs ``memory``, as it would have. Its stored checkpoint, if any, was made for the
  settings without the key: the worker refuses it and the run starts over (the same results).

The same goes for ``evaluation.analysis_gammas``, the policy-size analysis's readings besides
``learner.gamma`` (default: 1.0, claim 5's other reading). A run whose settings lack it was
analysed at ``learner.gamma`` alone, so its settings get ``analysis_gammas = []`` the same way,
and a stored run never claims a reading it does not have.

Rows are read and written in batches, in Python, so the same code runs on SQLite and
PostgreSQL. ``downgrade`` removes the key again where it says ``memory`` (revision 0007's code
refuses unknown settings) and refuses to run while any stored settings use ``sgim-acts``, which
that code cannot run; it drops ``analysis_gammas`` (that code makes no further reading).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import sqlalchemy as sa
from alembic import op

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

BEFORE = "memory"  # what every run stored before the setting ran
TABLES = ("runs", "experiments")
BATCH = 500


def _table(name: str) -> sa.TableClause:
    return sa.table(name, sa.column("id", sa.Integer()), sa.column("settings", sa.JSON()))


def _rows(table: sa.TableClause) -> Iterator[list[tuple[int, Any]]]:
    """``(id, settings)`` in batches of ids, ascending (one query per batch: large tables are
    never held at once)."""
    conn = op.get_bind()
    last = -1
    while True:
        query = (
            sa.select(table.c.id, table.c.settings)
            .where(table.c.id > last)
            .order_by(table.c.id)
            .limit(BATCH)
        )
        batch = [(int(i), s) for i, s in conn.execute(query)]
        if not batch:
            return
        yield batch
        last = batch[-1][0]


def _write(table: sa.TableClause, changed: list[dict[str, Any]]) -> None:
    if changed:
        statement = (
            sa.update(table)
            .where(table.c.id == sa.bindparam("row_id"))
            .values(settings=sa.bindparam("new_settings"))
        )
        op.get_bind().execute(statement, changed)


def _with_measure(settings: Any) -> Any | None:
    """The settings with ``learner.progress = memory`` and ``evaluation.analysis_gammas = []``
    added where absent, or ``None`` if both are already named."""
    if not isinstance(settings, dict):
        return None
    new = dict(settings)
    learner = settings.get("learner")
    if learner is None:
        new["learner"] = {"progress": BEFORE}
    elif isinstance(learner, dict) and "progress" not in learner:
        new["learner"] = {**learner, "progress": BEFORE}
    evaluation = settings.get("evaluation")
    if evaluation is None:
        new["evaluation"] = {"analysis_gammas": []}
    elif isinstance(evaluation, dict) and "analysis_gammas" not in evaluation:
        new["evaluation"] = {**evaluation, "analysis_gammas": []}
    return None if new == settings else new


def _without_measure(settings: Any) -> Any | None:
    if not isinstance(settings, dict):
        return None
    new = dict(settings)
    learner = settings.get("learner")
    if isinstance(learner, dict) and learner.get("progress") == BEFORE:
        new["learner"] = {k: v for k, v in learner.items() if k != "progress"}
    evaluation = settings.get("evaluation")
    if isinstance(evaluation, dict) and "analysis_gammas" in evaluation:
        new["evaluation"] = {k: v for k, v in evaluation.items() if k != "analysis_gammas"}
    return None if new == settings else new


def upgrade() -> None:
    for name in TABLES:
        table = _table(name)
        for batch in _rows(table):
            changed = []
            for row_id, settings in batch:
                new = _with_measure(settings)
                if new is not None:
                    changed.append({"row_id": row_id, "new_settings": new})
            _write(table, changed)


def downgrade() -> None:
    for name in TABLES:
        table = _table(name)
        for batch in _rows(table):
            for row_id, settings in batch:
                learner = settings.get("learner") if isinstance(settings, dict) else None
                progress = learner.get("progress") if isinstance(learner, dict) else None
                if progress not in (None, BEFORE):
                    raise RuntimeError(
                        f"{name} {row_id} uses learner.progress={progress!r}, which revision "
                        "0007's code cannot run: delete such runs and experiments first"
                    )
    for name in TABLES:
        table = _table(name)
        for batch in _rows(table):
            changed = []
            for row_id, settings in batch:
                new = _without_measure(settings)
                if new is not None:
                    changed.append({"row_id": row_id, "new_settings": new})
            _write(table, changed)
