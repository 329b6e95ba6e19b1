"""Tokens over HTTP: what an admin sends to make one, and what is shown of them (never a hash;
the token itself only once, in the answer that made it)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import Path
from pydantic import BaseModel, ConfigDict, Field, StrictInt

from server.db.models import Token
from server.schemas.common import MAX_INT, UTCDateTime
from server.stores.auth import MAX_LIFETIME_SECONDS, token_state
from worker.settings_types import Integer

TokenId = Annotated[Integer, Path(ge=1, le=MAX_INT)]
Scope = Literal["worker", "admin"]


class TokenCreate(BaseModel):
    """``expires_in_seconds`` null: the token never expires (it can still be revoked)."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1, max_length=200, pattern=r"\S")
    scope: Scope
    expires_in_seconds: StrictInt | None = Field(None, ge=1, le=MAX_LIFETIME_SECONDS)


class TokenCreated(BaseModel):
    id: int
    token: str
    name: str
    scope: Scope
    expires_at: UTCDateTime | None


class TokenPublic(BaseModel):
    id: int
    name: str
    scope: Scope
    state: Literal["active", "expired", "revoked"]
    created_at: UTCDateTime
    last_used_at: UTCDateTime | None
    expires_at: UTCDateTime | None
    revoked_at: UTCDateTime | None

    @classmethod
    def of(cls, row: Token) -> TokenPublic:
        return cls(
            id=row.id,
            name=row.name,
            scope=row.scope,  # type: ignore[arg-type]
            state=token_state(row),  # type: ignore[arg-type]
            created_at=row.created_at,
            last_used_at=row.last_used_at,
            expires_at=row.expires_at,
            revoked_at=row.revoked_at,
        )


class LoginCodeCreated(BaseModel):
    """A dashboard login link's one-time code: ``url`` is the link as this request reached the
    server (``impb token login --url`` prints another address instead)."""

    code: str
    url: str
    expires_at: UTCDateTime
    expires_in_seconds: float
