"""The tables. Runs carry their queue state; an episode log is stored as one blob per upload.

The episode log of a 25,000-iteration run is millions of numbers: one row per uploaded batch
(``EpisodeChunk``, the batch's own ``.npz`` bytes) keeps writes and exports to a few dozen rows.
Results (curves, analysis, regions) live apart from ``runs`` so listing runs stays light.

Runs, experiments and tokens never reuse an id, so a bookmark, a compare link or an export
naming a deleted one never names another: SQLite's ``AUTOINCREMENT`` (without it SQLite hands
out the largest id + 1, a deleted newest row's id again); PostgreSQL's sequences never go back.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import (
    JSON,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    TypeDecorator,
    text,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

from server.stores.run_status import RunStatus

NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class StatusColumn(TypeDecorator[RunStatus]):
    """``runs.status``: the enum's string in the database (``VARCHAR(16)`` as ever, no
    migration), a ``RunStatus`` in Python; a string that is not a status is refused on write."""

    impl = String(16)
    cache_ok = True

    def process_bind_param(self, value: Any, dialect: Dialect) -> str | None:
        return None if value is None else RunStatus(value).value

    def process_result_value(self, value: Any, dialect: Dialect) -> RunStatus | None:
        return None if value is None else RunStatus(value)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)


class Experiment(Base):
    __tablename__ = "experiments"
    __table_args__ = ({"sqlite_autoincrement": True},)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    description: Mapped[str] = mapped_column(Text, default="")
    algorithms: Mapped[list[str]] = mapped_column(JSON)
    seeds: Mapped[list[int]] = mapped_column(JSON)
    settings: Mapped[dict[str, Any]] = mapped_column(JSON)  # the shared settings of a sweep
    created_at: Mapped[datetime] = mapped_column(DateTime)
    # A grid: setting path -> values (``worker.grid``); {} for algorithms x seeds alone.
    grid: Mapped[dict[str, Any]] = mapped_column(JSON, server_default=text("'{}'"))
    # Which cells the grid has (``worker.grid.Design``): "grid" or "one-at-a-time".
    design: Mapped[str] = mapped_column(String(32), server_default="grid")
    tags: Mapped[list[str]] = mapped_column(JSON, server_default=text("'[]'"))
    notes: Mapped[str] = mapped_column(Text, server_default="")
    # The plugins its runs run, at the versions it started with (``server.stores.plugin_versions``):
    # {"worlds": {name: version}, "learners": {name: version}}; its later runs run the same.
    # (NULL only for a row written by code older than this column: migration 0011 fills them.)
    plugins: Mapped[dict[str, dict[str, str]] | None] = mapped_column(JSON)


class Run(Base):
    __tablename__ = "runs"
    __table_args__ = (
        Index("ix_runs_status_queued_at", "status", "queued_at", "id"),
        Index("ix_runs_experiment_id", "experiment_id"),
        {"sqlite_autoincrement": True},
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    experiment_id: Mapped[int | None] = mapped_column(
        ForeignKey("experiments.id", ondelete="CASCADE")
    )
    algorithm: Mapped[str] = mapped_column(String(32))  # its learner's name
    # The world it runs in and the versions of its world and learner: only a worker that has
    # both at these versions claims it (``queue.claim``). The defaults name what every run
    # stored before plugins ran (migration 0011).
    world: Mapped[str] = mapped_column(String(64), server_default="arm")
    world_version: Mapped[str] = mapped_column(String(32), server_default="1.0")
    learner_version: Mapped[str] = mapped_column(String(32), server_default="1.0")
    seed: Mapped[int] = mapped_column(Integer)
    iterations: Mapped[int] = mapped_column(Integer)
    settings: Mapped[dict[str, Any]] = mapped_column(JSON)
    status: Mapped[RunStatus] = mapped_column(StatusColumn())
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    max_attempts: Mapped[int] = mapped_column(Integer)
    worker: Mapped[str | None] = mapped_column(String(200))
    lease_id: Mapped[str | None] = mapped_column(String(64))
    # The token that claimed the latest attempt (``tokens.id``, without a foreign key: the
    # column is one plain ADD COLUMN on SQLite): its lease is honoured only from that token and
    # the run's ``worker`` name (``queue.LeaseOwner``).
    lease_token_id: Mapped[int | None] = mapped_column(Integer)
    lease_expires_at: Mapped[datetime | None] = mapped_column(DateTime)
    created_at: Mapped[datetime] = mapped_column(DateTime)
    queued_at: Mapped[datetime] = mapped_column(DateTime)
    started_at: Mapped[datetime | None] = mapped_column(DateTime)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime)
    heartbeat_at: Mapped[datetime | None] = mapped_column(DateTime)
    iteration: Mapped[int] = mapped_column(Integer, default=0)
    rate: Mapped[float | None] = mapped_column(Float)
    errors: Mapped[dict[str, float] | None] = mapped_column(JSON)
    global_error: Mapped[float | None] = mapped_column(Float)
    records: Mapped[int] = mapped_column(Integer, default=0)  # episode records stored
    next_seq: Mapped[int] = mapped_column(Integer, default=0)  # the upload expected next
    # Leading iterations of the stored log a new attempt keeps (a checkpoint's): a claim cuts
    # the log beyond it and the attempt continues from resume_from + 1.
    resume_from: Mapped[int] = mapped_column(Integer, default=0, server_default="0")
    live_curves: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # while running
    seconds: Mapped[float | None] = mapped_column(Float)
    error: Mapped[str | None] = mapped_column(Text)
    # Live progress and failures: what the worker is doing now, its estimate of the
    # seconds left, and what kind of failure ended the run (``server.stores.failures``).
    phase: Mapped[str | None] = mapped_column(String(16))
    eta_seconds: Mapped[float | None] = mapped_column(Float)
    failure_kind: Mapped[str | None] = mapped_column(String(16))
    package_version: Mapped[str] = mapped_column(String(32))  # the server's at creation
    worker_version: Mapped[str | None] = mapped_column(String(32))  # the worker's that ran it
    # What it ran on (worker.protocol.PlatformInfo): CPU, numpy/numba/OpenBLAS versions, ...
    platform: Mapped[dict[str, str] | None] = mapped_column(JSON)
    # The CPU model of the latest attempt's worker (its claim's), the one a kept log was made
    # on; and why that attempt started from scratch instead of resuming, if it did.
    cpu: Mapped[str | None] = mapped_column(String(200))
    resume_note: Mapped[str | None] = mapped_column(Text)
    # The grid cell the run stands for: the grid paths its algorithm reads -> their values.
    cell: Mapped[dict[str, Any]] = mapped_column(JSON, server_default=text("'{}'"))
    name: Mapped[str | None] = mapped_column(String(200))
    tags: Mapped[list[str]] = mapped_column(JSON, server_default=text("'[]'"))
    notes: Mapped[str] = mapped_column(Text, server_default="")


class EpisodeChunk(Base):
    """One uploaded batch of episode records, as the worker sent it (``EpisodeBatch.to_bytes``)."""

    __tablename__ = "episode_chunks"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    seq: Mapped[int] = mapped_column(Integer, primary_key=True)
    first_iteration: Mapped[int] = mapped_column(Integer)
    count: Mapped[int] = mapped_column(Integer)
    digest: Mapped[str] = mapped_column(String(64))
    data: Mapped[bytes] = mapped_column(LargeBinary)


class RunResult(Base):
    """What a run hands over at the end (``worker.runner.RunOutput``'s dicts)."""

    __tablename__ = "run_results"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    curves: Mapped[dict[str, Any]] = mapped_column(JSON)
    analysis: Mapped[dict[str, Any]] = mapped_column(JSON)
    regions: Mapped[dict[str, Any]] = mapped_column(JSON)


class RunLog(Base):
    """The tail of a run's worker log (its lines, warnings, the traceback), bounded in size.

    Apart from ``runs`` (as results are) so that listing runs never reads logs."""

    __tablename__ = "run_logs"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    text: Mapped[str] = mapped_column(Text)
    dropped_bytes: Mapped[int] = mapped_column(Integer, default=0)  # cut from the head
    updated_at: Mapped[datetime] = mapped_column(DateTime)


class Token(Base):
    """An API token, kept only as its sha256. Refused once past ``expires_at`` or revoked."""

    __tablename__ = "tokens"
    __table_args__ = ({"sqlite_autoincrement": True},)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    scope: Mapped[str] = mapped_column(String(16))  # "admin" or "worker"
    hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(DateTime)
    last_used_at: Mapped[datetime | None] = mapped_column(DateTime)
    expires_at: Mapped[datetime | None] = mapped_column(DateTime)  # None: never
    revoked_at: Mapped[datetime | None] = mapped_column(DateTime)


class LoginCode(Base):
    """A one-time code of a login link, kept only as its sha256: exchanged once (``used_at``)
    for a dashboard session token of ``scope``, and only before ``expires_at``."""

    __tablename__ = "login_codes"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    hash: Mapped[str] = mapped_column(String(64), unique=True)
    scope: Mapped[str] = mapped_column(String(16))
    created_at: Mapped[datetime] = mapped_column(DateTime)
    expires_at: Mapped[datetime] = mapped_column(DateTime)
    used_at: Mapped[datetime | None] = mapped_column(DateTime)


class Worker(Base):
    """A worker seen by the server, with its last heartbeat."""

    __tablename__ = "workers"

    name: Mapped[str] = mapped_column(String(200), primary_key=True)
    host: Mapped[str] = mapped_column(String(200), default="")
    version: Mapped[str] = mapped_column(String(32), default="")
    first_seen_at: Mapped[datetime] = mapped_column(DateTime)
    last_seen_at: Mapped[datetime] = mapped_column(DateTime)
    run_id: Mapped[int | None] = mapped_column(Integer)  # the run it holds, if any
    runs_done: Mapped[int] = mapped_column(Integer, default=0)
    # What its last claim said it can run ({"worlds": {name: version}, "learners": {...}}) and
    # its CPU model: what a queued run's waiting reason is read against.
    plugins: Mapped[dict[str, dict[str, str]] | None] = mapped_column(JSON)
    cpu: Mapped[str | None] = mapped_column(String(200))


class RunCheckpoint(Base):
    """The last verified checkpoint of a run's current attempt (``worker.checkpoint`` format,
    stored as uploaded); a resumed attempt starts from it (``server.stores.checkpoints``)."""

    __tablename__ = "run_checkpoints"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    iteration: Mapped[int] = mapped_column(Integer)
    sha256: Mapped[str] = mapped_column(String(64))
    data: Mapped[bytes] = mapped_column(LargeBinary)
    stored_at: Mapped[datetime] = mapped_column(DateTime)


class RunStateChunk(Base):
    """A run's state (``worker.state_container``, megabytes: under 1 KB an iteration) in pieces of
    at most ``server.stores.run_states.CHUNK_BYTES``, so that it is written as it arrives and
    served one piece in memory at a time; keyed by its digest, which its checkpoint names
    (``server.stores.run_states``). A run keeps the state of its checkpoint, and at most one
    uploaded since."""

    __tablename__ = "run_state_chunks"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), primary_key=True)
    sha256: Mapped[str] = mapped_column(String(64), primary_key=True)
    seq: Mapped[int] = mapped_column(Integer, primary_key=True)
    data: Mapped[bytes] = mapped_column(LargeBinary)
