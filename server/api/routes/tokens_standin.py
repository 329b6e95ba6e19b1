"""STAND-IN for helper auth's contract 1 (``POST /api/tokens``), so that ``impb slurm`` can be
tested before auth's route lands; the integrator drops this file for auth's."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from fastapi import APIRouter
from pydantic import BaseModel, Field

from server.api.deps import AdminToken, DbDep
from server.auth import create_token

router = APIRouter(tags=["tokens"])


class TokenCreate(BaseModel):
    name: str = Field(min_length=1, max_length=200)
    scope: Literal["worker", "admin"] = "worker"
    expires_in_seconds: int | None = None


class TokenMade(BaseModel):
    token: str
    name: str
    scope: str
    expires_at: datetime | None = None


@router.post("/tokens", status_code=201)
def make_token(body: TokenCreate, db: DbDep, _: AdminToken) -> TokenMade:
    return TokenMade(
        token=create_token(db, body.name, body.scope), name=body.name, scope=body.scope
    )
