"""What a researcher does to stored experiments and runs: rename, tag, annotate, delete.

Deleting a run removes its episode log and results with it (the chunk and result rows; other
rows hanging off a run follow by ``ON DELETE CASCADE``). A running run is refused (cancel it
first): its worker would keep uploading into a run that no longer exists. The refusal is part
of the DELETE's own condition, so a run claimed in between is never deleted.
"""

from __future__ import annotations

from typing import Any, cast

from sqlalchemy import CursorResult, delete, func, select
from sqlalchemy.orm import Session

from server.db.models import EpisodeChunk, Experiment, Run, RunLog, RunResult, RunStateChunk
from server.db.session import Database
from server.errors import Conflict, InvalidInput
from server.schemas.experiments import ExperimentUpdate
from server.schemas.runs import RunUpdate
from server.stores.run_status import RunStatus
from server.stores.runs import get_experiment, get_run


def update_run(db: Database, run_id: int, body: RunUpdate) -> Run:
    given = body.model_fields_set
    with db.transaction() as s:
        run = get_run(s, run_id)
        if "name" in given:
            run.name = body.name
        if "tags" in given:
            run.tags = list(body.tags or [])
        if "notes" in given:
            run.notes = body.notes or ""
        s.flush()
        return run


def update_experiment(db: Database, experiment_id: int, body: ExperimentUpdate) -> Experiment:
    given = body.model_fields_set
    if "name" in given and body.name is None:
        raise InvalidInput("name: an experiment keeps a name (give a new one)")
    with db.transaction() as s:
        exp = get_experiment(s, experiment_id)
        if body.name is not None:
            exp.name = body.name
        if "description" in given:
            exp.description = body.description or ""
        if "tags" in given:
            exp.tags = list(body.tags or [])
        if "notes" in given:
            exp.notes = body.notes or ""
        s.flush()
        return exp


def _delete_run_data(s: Session, run_ids: Any) -> None:
    """Delete what runs ``run_ids`` (a list or a subquery of ids) stored besides their rows:
    their episode log, results, worker log and states, the one list of such tables."""
    for table in (EpisodeChunk, RunResult, RunLog, RunStateChunk):
        s.execute(delete(table).where(table.run_id.in_(run_ids)))


def delete_run(db: Database, run_id: int) -> None:
    with db.transaction() as s:
        gone = cast(
            CursorResult[Any],
            s.execute(
                delete(Run)
                .where(Run.id == run_id, Run.status != RunStatus.RUNNING)
                .execution_options(synchronize_session=False)
            ),
        ).rowcount
        if gone != 1:
            run = get_run(s, run_id)  # NotFound if there is none
            raise Conflict(f"run {run_id} is {run.status}: cancel it first, then delete it")
        _delete_run_data(s, [run_id])


def delete_experiment(db: Database, experiment_id: int) -> int:
    """Delete an experiment with all its runs; refused while any of them is running. Returns
    the number of runs deleted."""
    with db.transaction() as s:
        get_experiment(s, experiment_id)
        ids = select(Run.id).where(Run.experiment_id == experiment_id).scalar_subquery()
        _delete_run_data(s, ids)
        gone = cast(
            CursorResult[Any],
            s.execute(
                delete(Run)
                .where(Run.experiment_id == experiment_id, Run.status != RunStatus.RUNNING)
                .execution_options(synchronize_session=False)
            ),
        ).rowcount
        running = s.scalar(
            select(func.count()).select_from(Run).where(Run.experiment_id == experiment_id)
        )
        if running:
            raise Conflict(
                f"experiment {experiment_id} has {running} running run"
                f"{'s' if running != 1 else ''}: cancel them first, then delete it"
            )
        s.execute(
            delete(Experiment)
            .where(Experiment.id == experiment_id)
            .execution_options(synchronize_session=False)
        )
        return int(gone)
