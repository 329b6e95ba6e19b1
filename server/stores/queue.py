"""The run queue: claim, heartbeat, complete, fail, release, expire, cancel, re-queue.

Every transition is one conditional UPDATE whose row count says whether it happened (the pattern of
Optuna's and MLflow's job stores), made by ``transition``: a claim sets ``status='running'`` only
``WHERE status='queued'``, so two workers never both win a run; a worker's later calls quote the
lease id it was given and change the run only ``WHERE lease_id = :lease``, so a worker whose lease
expired cannot overwrite the run's next attempt. On PostgreSQL the candidate row is read ``FOR
UPDATE SKIP LOCKED`` so racing workers pick different runs instead of queueing behind one lock.

The row locks are taken in one order, so no two calls can wait on each other: a run's row
before its worker's. A heartbeat, a completion, a failure, a release, a cancel and a reap lock
the run, then write its worker's row; a reap takes one run a transaction, and a call that locks
several runs (``release_worker_runs``) takes them in id order. A claim locks its worker's row
first (so two claims under one name cannot both pass the count of what it holds), but it takes
its run ``SKIP LOCKED`` and so never waits on a run while holding the worker.

A lease is bound to who claimed it as well (``LeaseOwner``): the claiming token's id is kept on
the run (``lease_token_id``) and its worker name is the run's ``worker``, and a call quoting the
lease from another token, or naming another worker, finds it lost. The lease id never leaves its
worker, so this is defence in depth: a worker holding another's lease id by mistake (the tasks of
one ``impb slurm`` array share a token, each under its own worker name) cannot report into
another's run. The worker name is the caller's word (a header), so it separates workers that
share a token, not a token's holders from one another: the token is what authenticates.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any, cast

from sqlalchemy import ColumnElement, CursorResult, delete, or_, select, update
from sqlalchemy.orm import Session

from server.db.models import EpisodeChunk, Run, RunResult, RunStateChunk, Worker
from server.db.session import Database, utcnow
from server.errors import Conflict, InvalidInput, LeaseLost, NotFound, WorkerBusy
from server.stores import cpu_resume, plugin_versions
from server.stores.final_errors import final_values
from server.stores.plugin_versions import Installed
from server.stores.protocol_checks import (
    check_analysis,
    check_curves,
    check_progress,
    check_regions,
    run_settings,
)
from server.stores.run_status import LIVE, RETRYABLE, RunStatus
from worker.protocol import EpisodeBatch

CLAIM_TRIES = 8


def transition(
    s: Session,
    *where: ColumnElement[bool],
    start: RunStatus | tuple[RunStatus, ...],
    to: RunStatus,
    **values: Any,
) -> int:
    """Move the runs matching ``where`` whose status is ``start`` (one, or any of several) to
    ``to``, setting ``values`` too, in one conditional UPDATE; returns its row count.

    The status test is in the UPDATE itself, so of two racing callers exactly one changes a
    given run: 1 for one run says this call won, 0 that the run was not (or no longer) in a
    starting status, and the caller reads the run to say why. The session's objects are not
    synchronized: read the run again (``populate_existing``) after a transition."""
    starts = (start,) if isinstance(start, RunStatus) else start
    stmt = (
        update(Run)
        .where(*where, Run.status.in_(starts))
        .values(status=to, **values)
        .execution_options(synchronize_session=False)
    )
    return cast("CursorResult[Any]", s.execute(stmt)).rowcount


@dataclass(frozen=True)
class LeaseOwner:
    """Who quotes a lease: the calling token's id and the worker name it says it is (None when
    it says none: the token alone is then checked)."""

    token_id: int
    worker: str | None = None


def owns(run: Run, owner: LeaseOwner | None) -> bool:
    """Whether ``owner`` is who claimed the run's current attempt (None: not checked). A run
    claimed without a token recorded (by the queue directly, or before the column existed) is
    bound to its worker name alone."""
    if owner is None:
        return True
    if run.lease_token_id is not None and run.lease_token_id != owner.token_id:
        return False
    return owner.worker is None or owner.worker == run.worker


def _owned_by(owner: LeaseOwner | None) -> tuple[ColumnElement[bool], ...]:
    """``owns`` as conditions of a conditional UPDATE."""
    if owner is None:
        return ()
    token = or_(Run.lease_token_id.is_(None), Run.lease_token_id == owner.token_id)
    return (token,) if owner.worker is None else (token, Run.worker == owner.worker)


@dataclass(frozen=True)
class Claimed:
    run_id: int
    lease_id: str
    lease_seconds: float
    attempt: int
    settings: dict[str, Any]
    resume_from: int = 0  # iterations of the stored log this attempt keeps
    next_seq: int = 0  # the sequence number of its first upload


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
    db: Database,
    worker: str,
    lease_seconds: float,
    host: str = "",
    version: str = "",
    *,
    max_runs: int | None = None,
    token_id: int | None = None,
    plugins: Installed | None = None,
    cpu: str = "",
) -> Claimed | None:
    """The oldest queued run ``worker`` can run, now leased to it (and the token ``token_id``:
    the lease's later calls must come from them, ``LeaseOwner``); None when there is none.

    ``plugins``: what the worker has (``registry.installed()``'s shape); only a run whose world
    and learner it has at the run's recorded versions is handed to it (None: no such test, for
    callers that vouch for the worker). ``cpu``: the worker's CPU model, recorded on the run; a
    run of a world that differs by CPU resumes its kept log only on the same model
    (``cpu_resume``).

    ``max_runs``: a worker name holding that many running runs is refused (``WorkerBusy``); its
    worker row is locked first, so two claims under one name cannot both pass the count. The new
    attempt keeps the stored log up to the run's ``resume_from`` and the rest is cut."""
    if max_runs is not None:
        _ensure_worker(db, worker, host, version)
    for _ in range(CLAIM_TRIES):
        with db.transaction() as s:
            if max_runs is not None:
                s.get(Worker, worker, with_for_update=True)
                held = list(
                    s.scalars(
                        select(Run.id)
                        .where(Run.status == RunStatus.RUNNING, Run.worker == worker)
                        .order_by(Run.id)
                    )
                )
                if len(held) >= max_runs:
                    runs = ", ".join(str(r) for r in held[:5])
                    raise WorkerBusy(
                        f"worker {worker!r} holds run {runs} already, and a worker name may hold "
                        f"{max_runs} at once (IMPB_MAX_RUNS_PER_WORKER): complete, fail or "
                        "release it first"
                    )
            can_run = () if plugins is None else plugin_versions.runnable(plugins)
            row = s.execute(
                select(Run.id, Run.settings, Run.attempts)
                .where(Run.status == RunStatus.QUEUED, *can_run)
                .order_by(Run.queued_at, Run.id)
                .limit(1)
                .with_for_update(skip_locked=True)
            ).first()
            seen = {} if plugins is None else {"plugins": plugins, "cpu": cpu or None}
            if row is None:
                touch_worker(s, worker, host=host, version=version, run_id=None, **seen)
                return None
            now = utcnow()
            lease_id = uuid.uuid4().hex
            won = transition(
                s,
                Run.id == row.id,
                start=RunStatus.QUEUED,
                to=RunStatus.RUNNING,
                worker=worker,
                lease_id=lease_id,
                lease_token_id=token_id,
                lease_expires_at=now + timedelta(seconds=lease_seconds),
                attempts=Run.attempts + 1,
                started_at=now,
                heartbeat_at=now,
                finished_at=None,
                **_NO_PROGRESS,
            )
            if won != 1:
                continue  # another worker took it between our read and our update
            run = s.get(Run, row.id, populate_existing=True)
            assert run is not None
            run.resume_note = cpu_resume.refusal(run, cpu)
            if run.resume_note is not None:
                run.resume_from = 0
            run.cpu = cpu or None
            # A new attempt starts after the kept prefix: the previous attempt's rest goes.
            _cut_log(s, run)
            touch_worker(s, worker, host=host, version=version, run_id=row.id, **seen)
            return Claimed(
                row.id,
                lease_id,
                lease_seconds,
                row.attempts + 1,
                row.settings,
                resume_from=run.resume_from,
                next_seq=run.next_seq,
            )
    return None


_NO_PROGRESS: dict[str, Any] = {
    "rate": None,
    "errors": None,
    "global_error": None,
    "live_curves": None,
    "phase": None,
    "eta_seconds": None,
}
"""A lost or given-back attempt's progress: cleared, so a queued run shows none of it."""


def _ensure_worker(db: Database, name: str, host: str, version: str) -> None:
    """The worker's row exists (a row to lock: two first claims under one name race here)."""
    with db.transaction(write=False) as s:
        if s.get(Worker, name) is not None:
            return
    try:
        with db.transaction() as s:
            if s.get(Worker, name) is None:
                touch_worker(s, name, host=host, version=version)
    except Conflict:
        pass  # inserted by the other claim meanwhile


def _chunks(s: Session, run_id: int) -> list[Any]:
    return list(
        s.execute(
            select(EpisodeChunk.seq, EpisodeChunk.first_iteration, EpisodeChunk.count)
            .where(EpisodeChunk.run_id == run_id)
            .order_by(EpisodeChunk.seq)
        )
    )


def _prefix(chunks: list[Any]) -> int:
    """The last iteration of the stored log's contiguous prefix 1..k (0: none)."""
    end = 0
    for seq, (c_seq, first, count) in enumerate(chunks):
        if c_seq != seq or first != end + 1:
            break
        end += count
    return end


def _cut_log(s: Session, run: Run) -> None:
    """Keep the stored log's iterations 1..``resume_from`` (the batch holding the boundary cut
    to its head), delete the rest, and set the run's counters to what is kept."""
    keep = run.resume_from
    if keep <= 0:
        s.execute(delete(EpisodeChunk).where(EpisodeChunk.run_id == run.id))
        kept_seqs = 0
        keep = 0
    else:
        chunks = _chunks(s, run.id)
        keep = min(keep, _prefix(chunks))
        kept_seqs = 0
        for seq, first, count in chunks:
            if first > keep or seq != kept_seqs:
                break
            if first + count - 1 > keep:
                chunk = s.get(EpisodeChunk, (run.id, seq))
                assert chunk is not None
                head = EpisodeBatch.from_bytes(bytes(chunk.data)).part(0, keep - first + 1)
                chunk.data = head.to_bytes()
                chunk.digest = head.digest()
                chunk.count = len(head)
            kept_seqs += 1
        s.execute(
            delete(EpisodeChunk).where(EpisodeChunk.run_id == run.id, EpisodeChunk.seq >= kept_seqs)
        )
    run.resume_from = keep
    run.records = keep
    run.iteration = keep
    run.next_seq = kept_seqs


def set_resume_from(
    db: Database, run_id: int, lease_id: str, iteration: int, owner: LeaseOwner | None = None
) -> Run:
    """The run's next attempt keeps the stored log up to ``iteration`` (a stored checkpoint's).

    Only the lease holder may set it, and only to an iteration the stored log holds
    contiguously from 1; 0 makes the next attempt start from scratch."""
    with db.transaction() as s:
        run = leased_run(s, run_id, lease_id, owner)
        prefix = _prefix(_chunks(s, run_id))
        if not 0 <= iteration <= prefix:
            raise InvalidInput(
                f"iteration: {iteration} is not within the stored log's contiguous prefix "
                f"(iterations 1..{prefix}) of run {run_id}"
            )
        run.resume_from = iteration
        return run


def _why_not(s: Session, run_id: int, lease_id: str, owner: LeaseOwner | None = None) -> Run:
    """The run behind a failed conditional update, raising the error that explains it."""
    run = s.get(Run, run_id)
    if run is None:
        raise NotFound(f"run {run_id} not found")
    if run.lease_id != lease_id:
        raise LeaseLost(f"run {run_id}: lease_id is not the run's current lease (expired?)")
    if not owns(run, owner):
        raise LeaseLost(
            f"run {run_id}: the lease was claimed by another worker (another token or worker "
            "name): only the claiming worker may use it"
        )
    if run.status != RunStatus.RUNNING:
        raise LeaseLost(f"run {run_id} is {run.status}")
    return run


def heartbeat(
    db: Database,
    run_id: int,
    lease_id: str,
    lease_seconds: float,
    *,
    iteration: int | None,
    rate: float | None,
    errors: dict[str, float] | None,
    global_error: float | None,
    curves: dict[str, Any] | None = None,
    phase: str | None = None,
    eta_seconds: float | None = None,
    owner: LeaseOwner | None = None,
) -> tuple[bool, str, datetime | None]:
    """Renew the lease and record progress; returns (cancelled, status, new expiry).

    ``iteration`` None: no progress yet (the lease is renewed, nothing else changes). Progress
    is checked against the run (``protocol_checks.check_progress``); refused progress renews
    nothing. ``curves`` become the run's live curves; ``phase`` and ``eta_seconds`` say what
    the worker is doing and how long it expects to take."""
    now = utcnow()
    expires = now + timedelta(seconds=lease_seconds)
    with db.transaction() as s:
        run = s.get(Run, run_id, with_for_update=True)
        if run is None:
            raise NotFound(f"run {run_id} not found")
        mine = run.lease_id == lease_id and owns(run, owner)
        if mine and run.status == RunStatus.CANCELLED:
            return True, RunStatus.CANCELLED, None
        if not mine or run.status != RunStatus.RUNNING:
            _why_not(s, run_id, lease_id, owner)
        check_progress(
            run_settings(run.settings),
            run.iteration,
            iteration=iteration,
            errors=errors,
            global_error=global_error,
            curves=curves,
        )
        run.lease_expires_at = expires
        run.heartbeat_at = now
        if iteration is not None:
            run.iteration = iteration
            run.rate = rate
            run.errors = errors
            run.global_error = global_error
        if curves is not None:
            run.live_curves = curves
        run.phase = phase
        run.eta_seconds = eta_seconds
        if run.worker:
            touch_worker(s, run.worker, run_id=run_id)
        return False, RunStatus.RUNNING, expires


def leased_run(s: Session, run_id: int, lease_id: str, owner: LeaseOwner | None = None) -> Run:
    """The run if ``lease_id`` is its live lease (and ``owner`` who claimed it), else the error
    that says why not.

    The row is locked (``FOR UPDATE`` on PostgreSQL; SQLite's write transactions are serial
    already) so a claim of the run's next attempt cannot slip in between this check and the
    caller's writes: a stale worker's upload can never land in the new attempt's log."""
    run = s.get(Run, run_id, with_for_update=True)
    if run is None:
        raise NotFound(f"run {run_id} not found")
    if run.lease_id != lease_id or run.status != RunStatus.RUNNING or not owns(run, owner):
        _why_not(s, run_id, lease_id, owner)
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
    platform: dict[str, str] | None = None,
    owner: LeaseOwner | None = None,
) -> Run:
    """The run succeeded: only with its stored log exactly its iterations 1..N, and curves on
    its whole evaluation schedule (the worker's own count is not trusted)."""
    with db.transaction() as s:
        now = utcnow()
        run = leased_run(s, run_id, lease_id, owner)
        settings = run_settings(run.settings)
        chunks = _chunks(s, run_id)
        prefix, total = _prefix(chunks), sum(c.count for c in chunks)
        if prefix != run.iterations or total != run.iterations:
            # A run is complete only with its whole episode log: a lost batch must not make a
            # "succeeded" run with a short log.
            raise Conflict(
                f"run {run_id} has {total} episode records stored (iterations 1..{prefix} in "
                f"order) but {run.iterations} iterations: a run completes only with iterations "
                f"1..{run.iterations} stored; upload the missing batches first"
            )
        if iterations_done != run.iterations:
            raise Conflict(
                f"iterations_done: run {run_id} has {run.iterations} iterations, the worker "
                f"reports {iterations_done} done"
            )
        check_curves("curves", curves, settings, None)
        check_analysis(analysis, settings)
        check_regions(regions, settings)
        run.status = RunStatus.SUCCEEDED
        run.finished_at = now
        run.lease_expires_at = None
        run.iteration = run.iterations
        run.seconds = seconds
        run.error = None
        run.worker_version = version or None
        run.platform = platform
        run.live_curves = None
        for name, value in final_values(curves).items():  # the final evaluation, for the run list
            setattr(run, name, value)
        s.merge(RunResult(run_id=run_id, curves=curves, analysis=analysis, regions=regions))
        # A finished run resumes no more: its states (megabytes) go, its checkpoint row stays.
        s.execute(delete(RunStateChunk).where(RunStateChunk.run_id == run_id))
        if run.worker:
            w = s.get(Worker, run.worker)
            if w is not None:
                w.runs_done += 1
                w.run_id = None
                w.last_seen_at = now
        return run


def fail(
    db: Database,
    run_id: int,
    lease_id: str,
    error: str,
    kind: str = "error",
    owner: LeaseOwner | None = None,
) -> Run:
    """A run whose worker reported an error: failed at once (runs are deterministic); ``kind``
    is a ``server.stores.failures.FailureKind``."""
    with db.transaction() as s:
        done = transition(
            s,
            Run.id == run_id,
            Run.lease_id == lease_id,
            *_owned_by(owner),
            start=RunStatus.RUNNING,
            to=RunStatus.FAILED,
            finished_at=utcnow(),
            lease_expires_at=None,
            error=error,
            failure_kind=kind,
        )
        if done != 1:
            _why_not(s, run_id, lease_id, owner)
        run = s.get(Run, run_id, populate_existing=True)
        assert run is not None
        _free_worker(s, run.worker)
        return run


def _back_to_queue(s: Session, run: Run) -> None:
    """The run queued again: no lease, no progress, its log cut back to ``resume_from``."""
    run.status = RunStatus.QUEUED
    run.worker = None
    run.lease_id = None
    run.lease_expires_at = None
    for k, v in _NO_PROGRESS.items():
        setattr(run, k, v)
    _cut_log(s, run)


def release(db: Database, run_id: int, lease_id: str, owner: LeaseOwner | None = None) -> Run:
    """A worker shutting down gives its run back: queued again, the attempt not counted."""
    with db.transaction() as s:
        run = leased_run(s, run_id, lease_id, owner)
        holder = run.worker
        _back_to_queue(s, run)
        run.attempts = run.attempts - 1
        _free_worker(s, holder)
        return run


def _free_worker(s: Session, name: str | None) -> None:
    if name:
        w = s.get(Worker, name)
        if w is not None:
            w.run_id = None


def reap(db: Database, now: datetime | None = None) -> int:
    """Runs whose lease expired go back to the queue, or fail after ``max_attempts`` claims.

    Each run is reaped in a transaction of its own, in id order, so a reaper holds at most one
    run's row lock at a time (and then its worker's row: the run before the worker, as every
    other call that locks both takes them). One transaction over every expired run would hold
    the runs already reaped while waiting on the next: two reapers (two server processes)
    sweeping in different orders, with a worker's heartbeat queued on a run between them, were
    a deadlock PostgreSQL broke by aborting the heartbeat."""
    now = now or utcnow()
    with db.transaction(write=False) as s:
        expired = s.execute(
            select(Run.id, Run.lease_id, Run.attempts, Run.max_attempts, Run.worker)
            .where(Run.status == RunStatus.RUNNING, Run.lease_expires_at < now)
            .order_by(Run.id)
        ).all()
    changed = 0
    for row in expired:
        with db.transaction() as s:
            changed += _reap_one(s, row, now)
    return changed


def _reap_one(s: Session, row: Any, now: datetime) -> int:
    """Reap one run read as expired (1), unless a heartbeat or another reaper got to it first
    (0)."""
    lost = f"attempt {row.attempts} lost its lease (worker {row.worker} stopped reporting)"
    requeued = row.attempts < row.max_attempts
    if requeued:
        to = RunStatus.QUEUED
        values: dict[str, Any] = {
            "worker": None,
            "lease_id": None,
            "lease_expires_at": None,
            "error": lost,
            **_NO_PROGRESS,
        }
    else:
        to = RunStatus.FAILED
        values = {
            "lease_expires_at": None,
            "finished_at": now,
            "error": f"{lost}; gave up after {row.attempts} attempts",
            "failure_kind": "lost",
        }
    # The lease and its expiry are tested again in the UPDATE: a heartbeat committed since the
    # SELECT (another server process, PostgreSQL's READ COMMITTED) has renewed the lease.
    done = transition(
        s,
        Run.id == row.id,
        Run.lease_id == row.lease_id,
        Run.lease_expires_at < now,
        start=RunStatus.RUNNING,
        to=to,
        **values,
    )
    if done == 1:
        _free_worker(s, row.worker)
        if requeued:
            run = s.get(Run, row.id, populate_existing=True)
            assert run is not None
            _cut_log(s, run)
    return done


def release_worker_runs(db: Database, workers: list[str]) -> int:
    """Put back every run held by ``workers`` (``impb serve`` stopping its local workers)."""
    if not workers:
        return 0
    with db.transaction() as s:
        held = list(
            s.scalars(
                select(Run)
                .where(Run.status == RunStatus.RUNNING, Run.worker.in_(workers))
                .order_by(Run.id)
                .with_for_update()
            )
        )
        for run in held:
            _back_to_queue(s, run)
            run.attempts = run.attempts - 1
        s.execute(
            update(Worker)
            .where(Worker.name.in_(workers))
            .values(run_id=None)
            .execution_options(synchronize_session=False)
        )
        return len(held)


def cancel(db: Database, run_id: int) -> Run:
    """Cancel a queued or running run; a running one's worker learns it at its next heartbeat."""
    with db.transaction() as s:
        done = transition(
            s,
            Run.id == run_id,
            start=LIVE,
            to=RunStatus.CANCELLED,
            finished_at=utcnow(),
            lease_expires_at=None,
        )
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
        done = transition(
            s,
            Run.id == run_id,
            start=RETRYABLE,
            to=RunStatus.QUEUED,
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
            resume_from=0,
            live_curves=None,
            error=None,
            failure_kind=None,
            resume_note=None,
        )
        run = s.get(Run, run_id, populate_existing=True)
        if run is None:
            raise NotFound(f"run {run_id} not found")
        if done != 1:
            raise Conflict(f"run {run_id} is {run.status}: only failed or cancelled runs re-queue")
        s.execute(delete(EpisodeChunk).where(EpisodeChunk.run_id == run_id))
        s.execute(delete(RunResult).where(RunResult.run_id == run_id))
        return run


def list_workers(db: Database) -> list[Worker]:
    """The workers the queue has seen, the most recently seen first."""
    with db.transaction(write=False) as s:
        return list(s.scalars(select(Worker).order_by(Worker.last_seen_at.desc())))
