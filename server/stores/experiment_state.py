"""Following and stopping a whole experiment: its progress with an estimate, and cancel-all."""

from __future__ import annotations

from sqlalchemy import case, func, select

from server.db.models import Run
from server.db.session import Database, utcnow
from server.errors import Conflict
from server.schemas.experiments import ExperimentProgress
from server.stores import queue
from server.stores.run_status import FINISHED, RETRYABLE, RunStatus
from server.stores.runs import get_experiment, status_counts


def progress(db: Database, experiment_id: int) -> ExperimentProgress:
    """Runs done and the iterations left over the running runs' summed rate (one query)."""
    with db.transaction(write=False) as s:
        get_experiment(s, experiment_id)
        counts = status_counts(s, [experiment_id])[experiment_id]
        done_its = case(
            (Run.status == RunStatus.SUCCEEDED, Run.iterations),
            (Run.status.in_(RETRYABLE), Run.iterations),
            else_=Run.iteration,
        )
        running_rate = case((Run.status == RunStatus.RUNNING, Run.rate), else_=None)
        its_done, its_total, rate = s.execute(
            select(
                func.coalesce(func.sum(done_its), 0),
                func.coalesce(func.sum(Run.iterations), 0),
                func.sum(running_rate),
            ).where(Run.experiment_id == experiment_id)
        ).one()
    runs = sum(counts.values())
    done = sum(counts.get(k, 0) for k in FINISHED)
    left = int(its_total) - int(its_done)
    eta = None
    if left == 0:
        eta = 0.0
    elif rate:
        eta = left / float(rate)
    return ExperimentProgress(
        experiment_id=experiment_id,
        runs=runs,
        done=done,
        status_counts=counts,
        iterations_done=int(its_done),
        iterations_total=int(its_total),
        rate=float(rate) if rate else None,
        eta_seconds=eta,
    )


def cancel(db: Database, experiment_id: int) -> int:
    """Cancel every queued or running run of the experiment; returns how many were cancelled.

    Queued runs go in one statement; running ones one by one through the queue (which frees
    their worker, who learns it at its next heartbeat). A run that finished meanwhile is left.
    """
    with db.transaction() as s:
        get_experiment(s, experiment_id)
        n = queue.transition(
            s,
            Run.experiment_id == experiment_id,
            start=RunStatus.QUEUED,
            to=RunStatus.CANCELLED,
            finished_at=utcnow(),
            lease_expires_at=None,
        )
        running = list(
            s.scalars(
                select(Run.id).where(
                    Run.experiment_id == experiment_id, Run.status == RunStatus.RUNNING
                )
            )
        )
    for run_id in running:
        try:
            queue.cancel(db, run_id)
            n += 1
        except Conflict:  # finished (or was cancelled) in between
            pass
    return int(n)
