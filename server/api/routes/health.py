"""The one unauthenticated call: is the server up, and which version is it."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel

from worker.protocol import PACKAGE_VERSION

router = APIRouter(tags=["health"])


class Health(BaseModel):
    status: str
    version: str


@router.get("/health")
def health() -> Health:
    return Health(status="ok", version=PACKAGE_VERSION)
