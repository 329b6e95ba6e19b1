"""The worker API's messages (the client side is ``worker.remote.client``, which cannot import
these).

What needs no run is checked here (finite numbers, lists of matching lengths); what depends on
the run's settings (its spaces, schedule, length) in ``server.stores.protocol_checks``.
"""

from __future__ import annotations

import itertools
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StrictInt, model_validator

from server.schemas.common import MAX_INT, UTCDateTime
from worker.protocol import PlatformInfo
from worker.settings_types import Integer

Error = Annotated[float, Field(ge=0, allow_inf_nan=False)]
"""An evaluation error: a distance, finite and non-negative (an unreached space scores the
evaluation's ``unreached_error``, never null)."""
MAX_SPACES = 64  # more keys than any world has spaces: refused before any per-run check
MAX_POINTS = 100_000  # more evaluation points than any schedule of 1,000,000 iterations has
MAX_POLICY_SIZE = 100  # learner.max_policy_size's upper bound
MAX_GOALS = 10_000_000  # evaluation.analysis_goals' upper bound
MAX_READINGS = 64  # more further readings than a run asks for


PluginName = Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_.+-]{0,63}$")]
PluginVersion = Annotated[str, Field(min_length=1, max_length=32)]
MAX_PLUGINS = 256  # of each kind in one claim


class PluginsIn(BaseModel):
    """What a worker can run: each kind's installed plugins and their versions
    (``worker.plugins.registry.installed()``)."""

    model_config = ConfigDict(extra="forbid")

    worlds: dict[PluginName, PluginVersion] = Field(max_length=MAX_PLUGINS)
    learners: dict[PluginName, PluginVersion] = Field(max_length=MAX_PLUGINS)


class ClaimRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    worker: str = Field(min_length=1, max_length=200, description="a name unique per process")
    host: str = Field("", max_length=200)
    version: str = Field("", max_length=32)
    protocol: Integer | None = Field(
        None,
        ge=0,
        le=MAX_INT,
        description="the worker's protocol version (worker.protocol.PROTOCOL_VERSION); a claim "
        "without one, or with another than the server's, is refused with 409",
    )
    plugins: PluginsIn | None = Field(
        None,
        description="the worlds and learners the worker has, with their versions: it is handed "
        "only a run whose world and learner it has at the versions the run recorded; omitted, "
        "the worker is taken to have the server's own (a client of the server's installation)",
    )
    cpu: str = Field(
        "",
        max_length=200,
        description="the worker's CPU model (worker.platform_info.cpu_model), recorded on the "
        "run: a run of a world whose results differ by CPU resumes only on the same model",
    )


class Assignment(BaseModel):
    run_id: int
    lease_id: str
    lease_seconds: float
    attempt: int
    settings: dict[str, Any]
    resume_from: int = Field(
        0,
        description="iterations of the stored log this attempt keeps; its uploads continue "
        "with iteration resume_from + 1",
    )
    next_seq: int = Field(0, description="the sequence number of this attempt's first upload")


class ClaimResponse(BaseModel):
    assignment: Assignment | None


class CurvesIn(BaseModel):
    """A run's evaluation curves: one finite error per evaluation point, per space and global."""

    model_config = ConfigDict(populate_by_name=True, extra="forbid")

    iterations: list[Annotated[Integer, Field(ge=0, le=MAX_INT)]] = Field(max_length=MAX_POINTS)
    spaces: dict[str, list[Error]] = Field(max_length=MAX_SPACES)
    global_: list[Error] = Field(alias="global")

    @model_validator(mode="after")
    def _aligned(self) -> CurvesIn:
        its = self.iterations
        if any(b <= a for a, b in itertools.pairwise(its)):
            raise ValueError("iterations must increase strictly")
        n = len(its)
        for name, values in [*self.spaces.items(), ("global", self.global_)]:
            if len(values) != n:
                raise ValueError(f"{name[:40]!r} has {len(values)} values for {n} iterations")
        if self.spaces and n:
            mean = np.mean(np.array(list(self.spaces.values()), dtype=float), axis=0)
            if not np.allclose(self.global_, mean, rtol=1e-9, atol=0.0):
                raise ValueError("global must be the mean of the spaces at each iteration")
        return self


Count = Annotated[StrictInt, Field(ge=0, le=MAX_GOALS)]
Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class SizeHistogramIn(BaseModel):
    """One space's policy sizes in a run's analysis: how many goals chose each size."""

    model_config = ConfigDict(extra="forbid")

    sizes: list[Annotated[StrictInt, Field(ge=1, le=MAX_POLICY_SIZE)]] = Field(
        max_length=MAX_POLICY_SIZE
    )
    counts: list[Count] = Field(max_length=MAX_POLICY_SIZE)

    @model_validator(mode="after")
    def _aligned(self) -> SizeHistogramIn:
        if any(b <= a for a, b in itertools.pairwise(self.sizes)):
            raise ValueError("sizes must increase strictly")
        if len(self.counts) != len(self.sizes):
            raise ValueError(f"{len(self.counts)} counts for {len(self.sizes)} sizes")
        return self


class ReadingIn(BaseModel):
    """The analysis at one gamma (``worker.runner.RunOutput.analysis``)."""

    model_config = ConfigDict(extra="forbid")

    gamma: Annotated[float, Field(gt=0, le=1000, strict=True, allow_inf_nan=False)]
    goals: Count
    spaces: dict[str, SizeHistogramIn] = Field(max_length=MAX_SPACES)


class AnalysisIn(ReadingIn):
    """A complete run's analysis: the reading at ``learner.gamma`` and the further ones."""

    readings: list[ReadingIn] = Field([], max_length=MAX_READINGS)


class InterestIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    policy: Finite = 0.0
    procedure: Finite = 0.0


class RegionIn(BaseModel):
    """One leaf of a space's interest tree: its raw bounds and points, its interests."""

    model_config = ConfigDict(extra="forbid")

    lo: list[Finite] = Field(max_length=MAX_SPACES)
    hi: list[Finite] = Field(max_length=MAX_SPACES)
    points: Annotated[StrictInt, Field(ge=0, le=MAX_INT)]
    interest: InterestIn


Phase = Literal["iterating", "evaluating", "analysing", "uploading"]


class HeartbeatRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    lease_id: str = Field(min_length=1, max_length=64)
    iteration: Integer | None = Field(
        None, ge=0, le=MAX_INT, description="iterations done; null: no progress yet"
    )
    rate: float | None = Field(None, ge=0, allow_inf_nan=False)
    errors: dict[str, Error] | None = Field(None, max_length=MAX_SPACES)
    global_error: Error | None = None
    curves: CurvesIn | None = Field(
        None, description="the run's curves so far (the schedule's points up to iteration)"
    )
    # Live runs: what the worker is doing, and its estimate of the seconds left (from its
    # measured rate).
    phase: Phase | None = None
    eta_seconds: float | None = Field(None, ge=0, le=1e9, allow_inf_nan=False)


class HeartbeatResponse(BaseModel):
    cancelled: bool
    status: str
    lease_expires_at: UTCDateTime | None


class UploadResponse(BaseModel):
    seq: int
    stored: bool  # False: this sequence number was already stored with the same content
    records: int  # records stored for the run so far


class CompleteRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    lease_id: str = Field(min_length=1, max_length=64)
    iterations_done: Integer = Field(ge=0, le=MAX_INT)
    seconds: float = Field(ge=0, allow_inf_nan=False)
    curves: CurvesIn
    analysis: dict[str, Any] = {}
    regions: dict[str, Any] = {}
    version: str = Field("", max_length=32)
    platform: PlatformInfo | None = None  # what it ran on (worker.platform_info)


class FailRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    lease_id: str = Field(min_length=1, max_length=64)
    error: str = Field(max_length=100_000)
    kind: Literal["settings", "error"] = Field(
        "error", description="settings: the run's settings were refused (re-running fails again)"
    )


class ReleaseRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    lease_id: str = Field(min_length=1, max_length=64)


class WorkerPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    name: str
    host: str
    version: str
    first_seen_at: UTCDateTime
    last_seen_at: UTCDateTime
    run_id: int | None
    runs_done: int
    plugins: dict[str, dict[str, str]] | None = Field(
        None, description="what its last claim said it can run"
    )
    cpu: str | None = None
