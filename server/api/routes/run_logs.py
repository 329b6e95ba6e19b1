"""A run's worker log: the worker uploads it (lease-checked), anyone with a token reads it."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field

from server.api.deps import AnyToken, DbDep, LeaseUser, SettingsDep
from server.schemas.common import RunId, UTCDateTime
from server.stores import run_logs

router = APIRouter(tags=["runs"])
MAX_LOG_CHARS = 2_000_000  # one upload; the stored tail is ``Settings.run_log_bytes``


class LogIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    lease_id: str = Field(min_length=1, max_length=64)
    text: str = Field(max_length=MAX_LOG_CHARS)


class LogPublic(BaseModel):
    text: str
    dropped_bytes: int = Field(description="bytes cut from the head to keep the size bound")
    updated_at: UTCDateTime


@router.put("/worker/runs/{run_id}/log")
def put_log(
    run_id: RunId, body: LogIn, db: DbDep, settings: SettingsDep, owner: LeaseUser
) -> LogPublic:
    got = run_logs.store(db, run_id, body.lease_id, body.text, settings.run_log_bytes, owner)
    return LogPublic(text="", dropped_bytes=got.dropped_bytes, updated_at=got.updated_at)


@router.get("/runs/{run_id}/log")
def get_log(run_id: RunId, db: DbDep, _: AnyToken) -> LogPublic:
    got = run_logs.load(db, run_id)
    return LogPublic(text=got.text, dropped_bytes=got.dropped_bytes, updated_at=got.updated_at)
