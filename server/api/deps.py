"""What routes depend on: the database, the settings, and who is calling (with which scope)."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request
from starlette.concurrency import run_in_threadpool

from server.auth import Principal, authenticate, cached
from server.db.session import Database
from server.errors import Forbidden
from server.settings import Settings

COOKIE = "impb_token"


# Async although they do no I/O: FastAPI runs a sync dependency in a worker thread, a hop that
# costs a route a wait for the interpreter lock whenever uploads keep it busy.
async def get_db(request: Request) -> Database:
    return request.app.state.db


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
CSRF_HEADER = "x-requested-with"
CSRF_VALUE = "impb"


def request_token(request: Request) -> str | None:
    """The bearer token, else the dashboard's cookie.

    The cookie is HttpOnly and SameSite=strict; on top of that a state-changing request that
    authenticates by cookie must carry ``X-Requested-With: impb``, a header a cross-site form
    cannot set (and a cross-site script cannot send without a CORS preflight we never grant).
    """
    header = request.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    cookie = request.cookies.get(COOKIE)
    unsafe = request.method not in SAFE_METHODS
    if cookie and unsafe and request.headers.get(CSRF_HEADER, "").lower() != CSRF_VALUE:
        raise Forbidden(
            "a request authenticated by the dashboard cookie must send "
            "X-Requested-With: impb (cross-site request protection)"
        )
    return cookie


async def get_principal(request: Request) -> Principal:
    """The caller, from ``Authorization: Bearer`` (or the dashboard's login cookie)."""
    token = request_token(request)
    if token:  # a token seen in the last seconds: no thread hop, no query
        hit = cached(request.app.state.db, token)
        if hit is not None:
            return hit
    return await run_in_threadpool(authenticate, request.app.state.db, token)


async def require_admin(principal: Annotated[Principal, Depends(get_principal)]) -> Principal:
    if not principal.is_admin:
        raise Forbidden(f"token {principal.name!r} has scope {principal.scope!r}; this needs admin")
    return principal


DbDep = Annotated[Database, Depends(get_db)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
AnyToken = Annotated[Principal, Depends(get_principal)]
AdminToken = Annotated[Principal, Depends(require_admin)]
