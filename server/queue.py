"""The run queue: claim, heartbeat, complete, fail, release, expire, cancel, re-queue.

Every transition is a conditional UPDATE whose row count says whether it happened (the pattern of
Optuna's and MLflow's job stores): a claim sets ``status='running'`` only ``WHERE status='queued'``,
so two workers never both win a run; a worker's later calls quote the lease id it was given and
change the run only ``WHERE lease_id = :lease``, so a worker whose lease expired cannot overwrite
the run's next attempt. On PostgreSQL the candidate row is read ``FOR UPDATE SKIP LOCKED`` so
racing workers pick different runs instead of queueing behind one lock.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import delete, select, update
from sqlalchemy.orm import Session

from server.db.models import EpisodeChunk, Run, RunResult, Worker
from server.db.session import Database, utcnow
from server.errors import Conflict, LeaseLost, NotFound

CLAIM_TRIES = 8


@dataclass(frozen=True)
class Claimed:
    run_id: int
    lease_id: str
    lease_seconds: float
    attempt: int
    settings: dict[str, Any]


def touch_worker(
    s: Session, name: str, *, host: str | None = None, version: str | None = None, **values: Any
) -> None:
    """Record that ``name`` was seen now (insert on first sight)."""
    now = utcnow()
    w = s.get(Worker, name)
    if w is None:
        w = Worker(name=name, host=host or "", version=version or "", first_seen_at=now)
        w.runs_done = 0
        s.add(w)
    w.last_seen_at = now
    if host:
        w.host = host
    if version:
        w.version = version
    for k, v in values.items():
        setattr(w, k, v)


def claim(
    db: Database, worker: str, lease_seconds: float, host: str = "", version: str = ""
) -> Claimed | None:
    """The oldest queued run, now leased to ``worker``; None when the queue is empty."""
    for _ in range(CLAIM_TRIES):
        with db.transaction() as s:
            row = s.execute(
                select(Run.id, Run.settings, Run.attempts)
                .where(Run.status == "queued")
                .order_by(Run.queued_at, Run.id)
                .limit(1)
                .with_for_update(skip_locked=True)
            ).first()
            if row is None:
                touch_worker(s, worker, host=host, version=version, run_id=None)
                return None
            now = utcnow()
            lease_id = uuid.uuid4().hex
            won = s.execute(
                update(Run)
                .where(Run.id == row.id, Run.status == "queued")
                .values(
                    status="running",
                    worker=worker,
                    lease_id=lease_id,
                    lease_expires_at=now + timedelta(seconds=lease_seconds),
                    attempts=Run.attempts + 1,
                    started_at=now,
                    heartbeat_at=now,
                    finished_at=None,
                    iteration=0,
                    rate=None,
                    records=0,
                    next_seq=0,
                )
                .execution_options(synchronize_session=False)
            ).rowcount
            if won != 1:
                continue  # another worker took it between our read and our update
            # A new attempt starts from iteration 0: the previous attempt's chunks go.
            s.execute(delete(EpisodeChunk).where(EpisodeChunk.run_id == row.id))
            touch_worker(s, worker, host=host, version=version, run_id=row.id)
            return Claimed(row.id, lease_id, lease_seconds, row.attempts + 1, row.settings)
    return None


def _why_not(s: Session, run_id: int, lease_id: str) -> Run:
    """The run behind a failed conditional update, raising the error that explains it."""
    run = s.get(Run, run_id)
    if run is None:
        raise NotFound(f"run {run_id} not found")
    if run.lease_id != lease_id:
        raise LeaseLost(f"run {run_id}: lease_id is not the run's current lease (expired?)")
    if run.status != "running":
        raise LeaseLost(f"run {run_id} is {run.status}")
    return run


def heartbeat(
    db: Database,
    run_id: int,
    lease_id: str,
    lease_seconds: float,
    *,
    iteration: int,
    rate: float | None,
    errors: dict[str, float] | None,
    global_error: float | None,
) -> tuple[bool, str, datetime | None]:
    """Renew the lease and record progress; returns (cancelled, status, new expiry)."""
    now = utcnow()
    expires = now + timedelta(seconds=lease_seconds)
    with db.transaction() as s:
        renewed = s.execute(
            update(Run)
            .where(Run.id == run_id, Run.lease_id == lease_id, Run.status == "running")
            .values(
                lease_expires_at=expires,
                heartbeat_at=now,
                iteration=iteration,
                rate=rate,
                errors=errors,
                global_error=global_error,
            )
            .execution_options(synchronize_session=False)
        ).rowcount
        if renewed == 1:
            worker = s.scalar(select(Run.worker).where(Run.id == run_id))
            if worker:
                touch_worker(s, worker, run_id=run_id)
            return False, "running", expires
        run = s.get(Run, run_id)
        if run is None:
            raise NotFound(f"run {run_id} not found")
        if run.lease_id == lease_id and run.status == "cancelled":
            return True, "cancelled", None
        _why_not(s, run_id, lease_id)
        raise LeaseLost(f"run {run_id}: lease lost")  # pragma: no cover - _why_not raised


def leased_run(s: Session, run_id: int, lease_id: str) -> Run:
    """The run if ``lease_id`` is its live lease, else the error that says why not.

    The row is locked (``FOR UPDATE`` on PostgreSQL; SQLite's write transactions are serial
    already) so a claim of the run's next attempt cannot slip in between this check and the
    caller's writes: a stale worker's upload can never land in the new attempt's log."""
    run = s.get(Run, run_id, with_for_update=True)
    if run is None:
        raise NotFound(f"run {run_id} not found")
    if run.lease_id != lease_id or run.status != "running":
        _why_not(s, run_id, lease_id)
    return run


def complete(
    db: Database,
    run_id: int,
    lease_id: str,
    *,
    curves: dict[str, Any],
    analysis: dict[str, Any],
    regions: dict[str, Any],
    iterations_done: int,
    seconds: float,
    version: str,
) -> Run:
    with db.transaction() as s:
        now = utcnow()
        stored = s.scalar(
            select(Run.records).where(
                Run.id == run_id, Run.lease_id == lease_id, Run.status == "running"
            )
        )
        if stored is not None and stored != iterations_done:
            # A run is complete only with its whole episode log: a lost batch must not make a
            # "succeeded" run with a short log.
            raise Conflict(
                f"run {run_id} has {stored} episode records stored but reports "
                f"{iterations_done} iterations done: upload the missing batches first"
            )
        done = s.execute(
            update(Run)
            .where(Run.id == run_id, Run.lease_id == lease_id, Run.status == "running")
            .values(
                status="succeeded",
                finished_at=now,
                lease_expires_at=None,
                iteration=iterations_done,
                seconds=seconds,
                error=None,
                worker_version=version or None,
            )
            .execution_options(synchronize_session=False)
        ).rowcount
        if done != 1:
            _why_not(s, run_id, lease_id)
        s.merge(RunResult(run_id=run_id, curves=curves, analysis=analysis, regions=regions))
        run = s.get(Run, run_id, populate_existing=True)
        assert run is not None
        if run.worker:
            w = s.get(Worker, run.worker)
            if w is not None:
                w.runs_done += 1
                w.run_id = None
                w.last_seen_at = now
        return run


def fail(db: Database, run_id: int, lease_id: str, error: str) -> Run:
    """A run whose worker reported an error: failed at once (runs are deterministic)."""
    with db.transaction() as s:
        done = s.execute(
            update(Run)
            .where(Run.id == run_id, Run.lease_id == lease_id, Run.status == "running")
            .values(status="failed", finished_at=utcnow(), lease_expires_at=None, error=error)
            .execution_options(synchronize_session=False)
        ).rowcount
        if done != 1:
            _why_not(s, run_id, lease_id)
        run = s.get(Run, run_id, populate_existing=True)
        assert run is not None
        _free_worker(s, run.worker)
        return run


def _given_back() -> dict[str, Any]:
    """A run handed back by its worker: queued again, and the attempt it used not counted."""
    return {
        "status": "queued",
        "worker": None,
        "lease_id": None,
        "lease_expires_at": None,
        "attempts": Run.attempts - 1,
        "iteration": 0,
    }


def release(db: Database, run_id: int, lease_id: str) -> Run:
    """A worker shutting down gives its run back: queued again, the attempt not counted."""
    with db.transaction() as s:
        holder = s.scalar(select(Run.worker).where(Run.id == run_id))
        done = s.execute(
            update(Run)
            .where(Run.id == run_id, Run.lease_id == lease_id, Run.status == "running")
            .values(**_given_back())
            .execution_options(synchronize_session=False)
        ).rowcount
        if done != 1:
            _why_not(s, run_id, lease_id)
        _free_worker(s, holder)
        run = s.get(Run, run_id, populate_existing=True)
        assert run is not None
        return run


def _free_worker(s: Session, name: str | None) -> None:
    if name:
        w = s.get(Worker, name)
        if w is not None:
            w.run_id = None


def reap(db: Database, now: datetime | None = None) -> int:
    """Runs whose lease expired go back to the queue, or fail after ``max_attempts`` claims."""
    now = now or utcnow()
    changed = 0
    with db.transaction() as s:
        expired = s.execute(
            select(Run.id, Run.lease_id, Run.attempts, Run.max_attempts, Run.worker).where(
                Run.status == "running", Run.lease_expires_at < now
            )
        ).all()
        for row in expired:
            lost = f"attempt {row.attempts} lost its lease (worker {row.worker} stopped reporting)"
            if row.attempts < row.max_attempts:
                values: dict[str, Any] = {
                    "status": "queued",
                    "worker": None,
                    "lease_id": None,
                    "lease_expires_at": None,
                    "error": lost,
                }
            else:
                values = {
                    "status": "failed",
                    "lease_expires_at": None,
                    "finished_at": now,
                    "error": f"{lost}; gave up after {row.attempts} attempts",
                }
            # The expiry is tested again in the UPDATE: a heartbeat committed since the SELECT
            # (another server process, PostgreSQL's READ COMMITTED) has renewed the lease.
            done = s.execute(
                update(Run)
                .where(
                    Run.id == row.id,
                    Run.lease_id == row.lease_id,
                    Run.status == "running",
                    Run.lease_expires_at < now,
                )
                .values(**values)
                .execution_options(synchronize_session=False)
            ).rowcount
            if done == 1:
                _free_worker(s, row.worker)
            changed += done
    return changed


def release_worker_runs(db: Database, workers: list[str]) -> int:
    """Put back every run held by ``workers`` (``impb serve`` stopping its local workers)."""
    if not workers:
        return 0
    with db.transaction() as s:
        done = s.execute(
            update(Run)
            .where(Run.status == "running", Run.worker.in_(workers))
            .values(**_given_back())
            .execution_options(synchronize_session=False)
        ).rowcount
        s.execute(
            update(Worker)
            .where(Worker.name.in_(workers))
            .values(run_id=None)
            .execution_options(synchronize_session=False)
        )
        return done


def cancel(db: Database, run_id: int) -> Run:
    """Cancel a queued or running run; a running one's worker learns it at its next heartbeat."""
    with db.transaction() as s:
        done = s.execute(
            update(Run)
            .where(Run.id == run_id, Run.status.in_(("queued", "running")))
            .values(status="cancelled", finished_at=utcnow(), lease_expires_at=None)
            .execution_options(synchronize_session=False)
        ).rowcount
        run = s.get(Run, run_id, populate_existing=True)
        if run is None:
            raise NotFound(f"run {run_id} not found")
        if done != 1:
            raise Conflict(f"run {run_id} is {run.status}: only queued or running runs cancel")
        _free_worker(s, run.worker)
        return run


def requeue(db: Database, run_id: int) -> Run:
    """A failed (or cancelled) run queued again from scratch, its attempts reset."""
    with db.transaction() as s:
        done = s.execute(
            update(Run)
            .where(Run.id == run_id, Run.status.in_(("failed", "cancelled")))
            .values(
                status="queued",
                attempts=0,
                worker=None,
                lease_id=None,
                lease_expires_at=None,
                queued_at=utcnow(),
                started_at=None,
                finished_at=None,
                iteration=0,
                rate=None,
                errors=None,
                global_error=None,
                records=0,
                next_seq=0,
                error=None,
            )
            .execution_options(synchronize_session=False)
        ).rowcount
        run = s.get(Run, run_id, populate_existing=True)
        if run is None:
            raise NotFound(f"run {run_id} not found")
        if done != 1:
            raise Conflict(f"run {run_id} is {run.status}: only failed or cancelled runs re-queue")
        s.execute(delete(EpisodeChunk).where(EpisodeChunk.run_id == run_id))
        s.execute(delete(RunResult).where(RunResult.run_id == run_id))
        return run
