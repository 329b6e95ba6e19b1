"""The worker API's messages (the client side is ``worker.client``, which cannot import these)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from server.schemas.common import MAX_INT, UTCDateTime


class ClaimRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    worker: str = Field(min_length=1, max_length=200, description="a name unique per process")
    host: str = Field("", max_length=200)
    version: str = Field("", max_length=32)


class Assignment(BaseModel):
    run_id: int
    lease_id: str
    lease_seconds: float
    attempt: int
    settings: dict[str, Any]


class ClaimResponse(BaseModel):
    assignment: Assignment | None


class HeartbeatRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    lease_id: str = Field(min_length=1, max_length=64)
    iteration: int = Field(0, ge=0, le=MAX_INT)
    rate: float | None = Field(None, ge=0)
    errors: dict[str, float] | None = None
    global_error: float | None = None


class HeartbeatResponse(BaseModel):
    cancelled: bool
    status: str
    lease_expires_at: UTCDateTime | None


class UploadResponse(BaseModel):
    seq: int
    stored: bool  # False: this sequence number was already stored with the same content
    records: int  # records stored for the run so far


class CurvesIn(BaseModel):
    model_config = ConfigDict(populate_by_name=True)

    iterations: list[int]
    spaces: dict[str, list[float | None]]
    global_: list[float | None] = Field(alias="global")


class CompleteRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    lease_id: str = Field(min_length=1, max_length=64)
    iterations_done: int = Field(ge=0, le=MAX_INT)
    seconds: float = Field(ge=0)
    curves: CurvesIn
    analysis: dict[str, Any] = {}
    regions: dict[str, Any] = {}
    version: str = Field("", max_length=32)


class FailRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    lease_id: str = Field(min_length=1, max_length=64)
    error: str = Field(max_length=100_000)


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
