"""Runs' checkpoints on the server: stored for the lease holder, verified, and handed to the
attempt that resumes the run.

A worker uploads its run's checkpoint (``worker.checkpoint``: versioned JSON with a SHA-256
over its canonical body) after the batches it covers. The server verifies the digest and
version, that it belongs to the run (settings digest) and that the stored log holds the
iterations it covers; then it keeps it (one per run, the latest) and marks the run resumable
from there (``queue.set_resume_from``: a later attempt keeps the stored log up to that iteration
and the claim cuts the rest). The attempt that resumes downloads the checkpoint and the kept log
(the stored batches, streamed one at a time in ``worker.journal`` framing) and, when the
checkpoint names one, the run's state (``server.stores.run_states``): it restores the state, or
replays the log when it has none or cannot use it; if it cannot use the checkpoint at all it
discards it (and its states), and the run's next attempt starts over.

Why the worker downloads the kept log rather than keeping its own copy: a resumed attempt runs
on whichever node claims it, usually not the one that was preempted, and the server holds that
log anyway (it is the run's result); downloading it costs one streamed GET of the stored batches
(23 MB for 25,000 records, 2.6 s on a loaded machine: ``bench/bench_resume_download.py``), small
beside replaying them (about 20 s of CPU for IM-PB), which restoring the state avoids.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator

from sqlalchemy import delete, select

from server.db.models import EpisodeChunk, RunCheckpoint
from server.db.session import Database, utcnow
from server.errors import Conflict, InvalidInput, NotFound
from server.stores import queue, run_states
from server.stores.queue import LeaseOwner
from worker.checkpoint import Checkpoint, CheckpointError, settings_digest
from worker.journal import frame
from worker.settings import RunSettings


def store(
    db: Database, run_id: int, lease_id: str, data: bytes, owner: LeaseOwner | None = None
) -> int:
    """Verify and keep the run's checkpoint; returns its iteration."""
    try:
        cp = Checkpoint.from_bytes(data)
    except CheckpointError as exc:
        raise InvalidInput(f"body: {exc}") from None
    with db.transaction() as s:
        run = queue.leased_run(s, run_id, lease_id, owner)
        if cp.settings_sha256 != settings_digest(RunSettings.model_validate(run.settings)):
            raise InvalidInput(f"body: checkpoint: not a checkpoint of run {run_id}'s settings")
        if cp.iteration > run.records:
            raise Conflict(
                f"checkpoint: iteration {cp.iteration}, but run {run_id} has "
                f"{run.records} records stored (upload the batches first)"
            )
        digest = _digest(data)
        run_states.keep_only(s, run_id, cp.state_sha256)
        row = s.get(RunCheckpoint, run_id)
        if row is None:
            s.add(
                RunCheckpoint(
                    run_id=run_id,
                    iteration=cp.iteration,
                    sha256=digest,
                    data=data,
                    stored_at=utcnow(),
                )
            )
        else:
            row.iteration, row.sha256, row.data, row.stored_at = (
                cp.iteration,
                digest,
                data,
                utcnow(),
            )
    try:
        queue.set_resume_from(db, run_id, lease_id, cp.iteration, owner)
    except Exception:
        with db.transaction() as s:  # not resumable from it after all: do not keep it
            s.execute(delete(RunCheckpoint).where(RunCheckpoint.run_id == run_id))
            run_states.drop(s, run_id)
        raise
    return cp.iteration


def load(db: Database, run_id: int, lease_id: str, owner: LeaseOwner | None = None) -> bytes:
    """The checkpoint the lease holder's attempt resumes from (404 when there is none)."""
    with db.transaction() as s:
        run = queue.leased_run(s, run_id, lease_id, owner)
        row = s.get(RunCheckpoint, run_id)
        if row is None or run.resume_from <= 0 or row.iteration != run.resume_from:
            raise NotFound(f"run {run_id}: no checkpoint to resume from")
        return bytes(row.data)


def kept_log(
    db: Database, run_id: int, lease_id: str, owner: LeaseOwner | None = None
) -> tuple[Iterator[bytes], int]:
    """The stored batches a resumed attempt keeps (iterations <= ``resume_from``), framed, and
    the sequence number of the attempt's next upload."""
    with db.transaction() as s:
        run = queue.leased_run(s, run_id, lease_id, owner)
        upto = run.resume_from
        seqs = list(
            s.scalars(
                select(EpisodeChunk.seq)
                .where(
                    EpisodeChunk.run_id == run_id,
                    EpisodeChunk.first_iteration + EpisodeChunk.count - 1 <= upto,
                )
                .order_by(EpisodeChunk.seq)
            )
        )
        next_seq = run.next_seq

    def chunks() -> Iterator[bytes]:
        for seq in seqs:  # one batch in memory at a time
            with db.transaction() as s:
                queue.leased_run(s, run_id, lease_id, owner)
                data = s.scalar(
                    select(EpisodeChunk.data).where(
                        EpisodeChunk.run_id == run_id, EpisodeChunk.seq == seq
                    )
                )
            if data is None:
                raise Conflict(f"run {run_id}: the kept log changed while it was read")
            yield frame(bytes(data))

    return chunks(), next_seq


def discard(db: Database, run_id: int, lease_id: str, owner: LeaseOwner | None = None) -> None:
    """Forget the run's checkpoint: its next attempt starts over from iteration 1."""
    with db.transaction() as s:
        queue.leased_run(s, run_id, lease_id, owner)
        s.execute(delete(RunCheckpoint).where(RunCheckpoint.run_id == run_id))
        run_states.drop(s, run_id)
    queue.set_resume_from(db, run_id, lease_id, 0, owner)


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()
