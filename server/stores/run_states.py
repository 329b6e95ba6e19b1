"""Runs' states on the server (``worker.state_container``): the lease holder uploads its run's
state before the checkpoint that names it, and the attempt that resumes the run downloads it
(``server.stores.checkpoints``; docs/service.md, "Checkpoints").

Where: in the database, in pieces of at most ``CHUNK_BYTES`` (``RunStateChunk``), keyed by the
run and the state's digest. A state is megabytes (under 1 KB an iteration: ~19 MB at 25,000
iterations, ~750 MB at 1,000,000 for IM-PB); in pieces it is written as the upload arrives and
served one piece in memory at a time, each in a transaction of its own, and it lives and goes
with its run as the episode log does (deleted with it, backed up with it, on SQLite and
PostgreSQL alike).

What is kept: the state that the run's checkpoint names, and at most one uploaded since (the
next checkpoint's, until it arrives). Storing a checkpoint drops every other; discarding it, or
the run completing, drops them all. The server verifies a state's own digest as it arrives
(its last 32 bytes are the SHA-256 of the rest) and that it is the one the upload declares; the
worker that resumes verifies it again, whole, against its checkpoint.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterator

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from server.db.models import RunCheckpoint, RunStateChunk
from server.db.session import Database
from server.errors import Conflict, InvalidInput, NotFound
from server.stores import queue
from server.stores.queue import LeaseOwner
from worker.checkpoint import Checkpoint, CheckpointError
from worker.state_container import DIGEST_BYTES

CHUNK_BYTES = 1 << 20
SHA256 = re.compile(r"^[0-9a-f]{64}$")


class Upload:
    """One state arriving: ``add`` its bytes in order, then ``finish`` (or ``abort``)."""

    def __init__(
        self, db: Database, run_id: int, lease_id: str, sha256: str, size: int,
        owner: LeaseOwner | None = None,
    ) -> None:  # fmt: skip
        if not SHA256.match(sha256):
            raise InvalidInput("X-State-Sha256: not a SHA-256 in lowercase hex")
        if size <= DIGEST_BYTES:
            raise InvalidInput(f"body: {size} bytes is not a state")
        self.db, self.run_id, self.lease_id, self.owner = db, run_id, lease_id, owner
        self.sha256, self.size = sha256, size
        self._hash = hashlib.sha256()
        self._pending = bytearray()
        self._seen = 0
        self._seq = 0
        self._trailer = bytearray()
        with db.transaction() as s:
            queue.leased_run(s, run_id, lease_id, owner)
            keep = _checkpoint_state(s, run_id)
            # The checkpoint's state sent again, and whole here: verified, not stored twice.
            self._skip = sha256 == keep and _stored_bytes(s, run_id, sha256) == size
            s.execute(  # this digest's earlier try, and states neither checkpointed nor this
                delete(RunStateChunk).where(
                    RunStateChunk.run_id == run_id,
                    RunStateChunk.sha256
                    != ("" if sha256 == keep and not self._skip else keep or ""),
                )
            )

    def add(self, data: bytes) -> None:
        """The next bytes of the body (stored a piece at a time)."""
        body_end = self.size - DIGEST_BYTES
        if self._seen + len(data) > self.size:
            raise InvalidInput(f"body: more than the {self.size} bytes declared")
        head = data[: max(0, body_end - self._seen)]
        self._hash.update(head)
        self._trailer += data[len(head) :]
        self._seen += len(data)
        self._pending += data
        while len(self._pending) >= CHUNK_BYTES:
            self._store(bytes(self._pending[:CHUNK_BYTES]))
            del self._pending[:CHUNK_BYTES]

    def finish(self) -> int:
        """Verify and keep it; its size."""
        if self._seen != self.size:
            self.abort()
            raise InvalidInput(f"body: {self._seen} bytes of the {self.size} declared")
        if self._pending:
            self._store(bytes(self._pending))
            self._pending.clear()
        digest = self._hash.hexdigest()
        if bytes(self._trailer).hex() != digest:
            self.abort()
            raise InvalidInput("body: state: its digest does not verify (corrupted or truncated)")
        if digest != self.sha256:
            self.abort()
            raise InvalidInput("body: state: not the state X-State-Sha256 names")
        return self.size

    def abort(self) -> None:
        """Forget what was stored of it."""
        if self._skip:
            return
        with self.db.transaction() as s:
            s.execute(
                delete(RunStateChunk).where(
                    RunStateChunk.run_id == self.run_id, RunStateChunk.sha256 == self.sha256
                )
            )

    def _store(self, data: bytes) -> None:
        if self._skip:
            return
        with self.db.transaction() as s:
            queue.leased_run(s, self.run_id, self.lease_id, self.owner)
            s.add(RunStateChunk(run_id=self.run_id, sha256=self.sha256, seq=self._seq, data=data))
        self._seq += 1


def keep_only(s: Session, run_id: int, sha256: str | None) -> None:
    """Inside the transaction storing a checkpoint: drop every state it does not name."""
    s.execute(
        delete(RunStateChunk).where(
            RunStateChunk.run_id == run_id, RunStateChunk.sha256 != (sha256 or "")
        )
    )


def drop(s: Session, run_id: int) -> None:
    s.execute(delete(RunStateChunk).where(RunStateChunk.run_id == run_id))


def load(
    db: Database, run_id: int, lease_id: str, owner: LeaseOwner | None = None
) -> tuple[Iterator[bytes], int]:
    """The state the resumed attempt's checkpoint names, as pieces, and its size (404 when the
    checkpoint names none or it is not all here)."""
    with db.transaction() as s:
        run = queue.leased_run(s, run_id, lease_id, owner)
        row = s.get(RunCheckpoint, run_id)
        if row is None or run.resume_from <= 0 or row.iteration != run.resume_from:
            raise NotFound(f"run {run_id}: no checkpoint to resume from")
        try:
            cp = Checkpoint.from_bytes(bytes(row.data))
        except CheckpointError:
            raise NotFound(f"run {run_id}: its checkpoint does not verify") from None
        sha, size = cp.state_sha256, cp.state_bytes
        if sha is None or size is None:
            raise NotFound(f"run {run_id}: its checkpoint names no state")
        pieces = s.execute(
            select(RunStateChunk.seq, func.length(RunStateChunk.data))
            .where(RunStateChunk.run_id == run_id, RunStateChunk.sha256 == sha)
            .order_by(RunStateChunk.seq)
        ).all()
    if [p.seq for p in pieces] != list(range(len(pieces))) or sum(p[1] for p in pieces) != size:
        raise NotFound(f"run {run_id}: the state its checkpoint names is not stored")

    def chunks() -> Iterator[bytes]:
        for seq in range(len(pieces)):  # one piece in memory at a time
            with db.transaction() as s:
                queue.leased_run(s, run_id, lease_id, owner)
                data = s.scalar(
                    select(RunStateChunk.data).where(
                        RunStateChunk.run_id == run_id,
                        RunStateChunk.sha256 == sha,
                        RunStateChunk.seq == seq,
                    )
                )
            if data is None:
                raise Conflict(f"run {run_id}: the state changed while it was read")
            yield bytes(data)

    return chunks(), size


def _stored_bytes(s: Session, run_id: int, sha256: str) -> int:
    total = s.scalar(
        select(func.sum(func.length(RunStateChunk.data))).where(
            RunStateChunk.run_id == run_id, RunStateChunk.sha256 == sha256
        )
    )
    return int(total or 0)


def _checkpoint_state(s: Session, run_id: int) -> str | None:
    row = s.get(RunCheckpoint, run_id)
    if row is None:
        return None
    try:
        return Checkpoint.from_bytes(bytes(row.data)).state_sha256
    except CheckpointError:
        return None
