"""Schemas shared by several resources."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Generic, TypeVar

from fastapi import Path
from pydantic import BaseModel, PlainSerializer

from worker.settings_types import Integer

T = TypeVar("T")


def _utc(value: datetime | None) -> str | None:
    if value is None:
        return None
    if value.tzinfo is None:
        value = value.replace(tzinfo=UTC)
    return value.isoformat().replace("+00:00", "Z")


UTCDateTime = Annotated[datetime, PlainSerializer(_utc, return_type=str)]
"""Stored naive (UTC); sent with a ``Z`` so a browser reads it right."""


MAX_INT = 2**31 - 1
"""The largest integer the database columns hold (PostgreSQL ``integer``): ids, offsets, counters
above it are refused with 422 at the edge instead of failing in the driver."""
RunId = Annotated[Integer, Path(ge=1, le=MAX_INT)]
ExperimentId = Annotated[Integer, Path(ge=1, le=MAX_INT)]


class Page(BaseModel, Generic[T]):
    items: list[T]
    total: int
    offset: int
    limit: int


class ErrorPublic(BaseModel):
    detail: str
    code: str


class InvalidPublic(BaseModel):
    """A 422: the service's own check (``detail`` a message naming the field, ``code``
    ``invalid``) or FastAPI's validation of the request (``detail`` a list of field errors)."""

    detail: str | list[dict[str, Any]]
    code: str | None = None


ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {"model": InvalidPublic, "description": "a body that cannot be parsed at all"},
    401: {"model": ErrorPublic, "description": "no token, or an unknown one"},
    403: {"model": ErrorPublic, "description": "the token's scope does not allow this"},
    404: {"model": ErrorPublic, "description": "an unknown id"},
    409: {"model": ErrorPublic, "description": "the state does not allow it (lease lost, ...)"},
    413: {"model": ErrorPublic, "description": "the body is over the size limit"},
    422: {"model": InvalidPublic, "description": "bad input; the message names the field"},
    503: {"model": ErrorPublic, "description": "storage unavailable; retry later"},
    507: {"model": ErrorPublic, "description": "the server's disk is full; reads still work"},
}
"""Every route's possible error answers, for the OpenAPI document (``{"detail", "code"}``)."""
