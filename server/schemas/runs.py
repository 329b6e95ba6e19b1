"""Runs: what a client sends to create one, and what it gets back."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field

from server.schemas.common import MAX_INT, UTCDateTime
from server.schemas.labels import Name, Notes, Tags
from server.stores.failures import FailureKind, summary
from server.stores.run_columns import setting_value
from server.stores.run_status import RunStatus
from worker.settings import RunSettings
from worker.settings_types import Integer


class RunCreate(BaseModel):
    """One run; ``settings`` is the wire format's ``RunSettings``, validated field by field."""

    model_config = ConfigDict(extra="forbid")

    settings: RunSettings
    experiment_id: Integer | None = Field(None, ge=1, le=MAX_INT)
    max_attempts: Integer | None = Field(None, ge=1, le=100)


class PluginRef(BaseModel):
    name: str
    version: str


class ProgressPublic(BaseModel):
    iteration: int
    iterations: int
    rate: float | None
    errors: dict[str, float] | None
    global_error: float | None
    phase: Literal["queued", "iterating", "evaluating", "analysing", "uploading"] | None = None
    eta_seconds: float | None = None


class RunPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    experiment_id: int | None
    algorithm: str
    seed: int
    iterations: int
    status: RunStatus
    attempts: int
    max_attempts: int
    worker: str | None
    created_at: UTCDateTime
    queued_at: UTCDateTime
    started_at: UTCDateTime | None
    finished_at: UTCDateTime | None
    heartbeat_at: UTCDateTime | None
    lease_expires_at: UTCDateTime | None
    progress: ProgressPublic
    records: int
    seconds: float | None
    error: str | None
    error_summary: str | None = None  # one line saying why a run failed
    failure_kind: FailureKind | None = None
    package_version: str
    worker_version: str | None
    platform: dict[str, str] | None = Field(
        None, description="what the run ran on: CPU, numpy/numba/OpenBLAS versions, ..."
    )
    name: str | None = None
    tags: list[str] = []
    notes: str = ""
    cell: dict[str, Any] = {}
    world: str = Field("arm", description="the world it runs in (an installed plugin's name)")
    plugins: dict[str, PluginRef] = Field(
        {},
        description="its world and learner with the versions it runs: {'world': {'name', "
        "'version'}, 'learner': {...}}; only a worker with both at these versions claims it",
    )
    cpu: str | None = Field(None, description="the CPU model of its latest attempt's worker")
    resume_note: str | None = Field(
        None, description="why its latest attempt started from scratch instead of resuming"
    )
    waiting_reason: str | None = Field(
        None,
        description="a queued run no connected worker can take: why (its world or learner at "
        "its version is on none of them); null otherwise",
    )
    columns: dict[str, Any] = Field(
        {},
        description="the settings the run list's ?columns= names, by dotted path, as the run "
        "holds them (null where its learner or world has no such setting); empty without it",
    )

    @classmethod
    def of(cls, run: Any, waiting_reason: str | None = None, columns: Sequence[str] = ()) -> Self:
        data = {f: getattr(run, f) for f in cls.model_fields if f not in DERIVED}
        status = RunStatus(run.status)
        running = status == RunStatus.RUNNING
        data["progress"] = ProgressPublic(
            # The records stored are iterations done: the count shown never lags behind them
            # (between heartbeats, or when a run fails or is cancelled between two).
            iteration=(
                run.iteration if status == RunStatus.QUEUED else max(run.iteration, run.records)
            ),
            iterations=run.iterations,
            rate=run.rate,
            errors=run.errors,
            global_error=run.global_error,
            phase=(run.phase or "iterating")
            if running
            else "queued"
            if status == RunStatus.QUEUED
            else None,
            eta_seconds=run.eta_seconds if running else None,
        )
        data["plugins"] = {
            "world": PluginRef(name=run.world, version=run.world_version),
            "learner": PluginRef(name=run.algorithm, version=run.learner_version),
        }
        data["waiting_reason"] = waiting_reason
        data["columns"] = {p: setting_value(run.settings, p) for p in columns}
        data["error_summary"] = summary(run.error)
        data["failure_kind"] = run.failure_kind if status == RunStatus.FAILED else None
        return cls.model_validate(data)


DERIVED = frozenset(
    {"progress", "error_summary", "failure_kind", "plugins", "waiting_reason", "columns"}
)


class RunUpdate(BaseModel):
    """Rename, tag, annotate; absent fields are left as they are (``name: null`` clears it)."""

    model_config = ConfigDict(extra="forbid")

    name: Name | None = None
    tags: Tags | None = None
    notes: Notes | None = None


class RunDetail(RunPublic):
    settings: dict[str, Any]


class CurvesPublic(BaseModel):
    """A run's evaluation curves: one value per schedule point, per space and global."""

    model_config = ConfigDict(populate_by_name=True)

    iterations: list[int]
    spaces: dict[str, list[float | None]]
    global_: list[float | None] = Field(alias="global")
    skipped: str | None = Field(
        None,
        description="present only when the stored curves fail the completion's checks (then "
        "answered empty): why",
    )
