"""What routes depend on: the database, the settings, and who is calling (with which scope)."""

from __future__ import annotations

from typing import Annotated
from urllib.parse import unquote

from fastapi import Depends, Header, Request
from fastapi.exceptions import RequestValidationError
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.concurrency import run_in_threadpool

from server.db.session import Database
from server.errors import Forbidden
from server.settings import Settings
from server.stores.auth import Principal, authenticate, cached
from server.stores.queue import LeaseOwner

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


BEARER = HTTPBearer(
    bearerFormat="impb token",
    description="an API token (`impb token create`; the admin token `impb serve` keeps in its "
    "data directory's `token` file); from the dashboard, its login cookie",
    auto_error=False,
)
"""The security scheme ``openapi.json`` declares (Swagger UI's "Authorize"); the token is read
by ``request_token``, which also takes the dashboard's cookie."""


async def get_principal(
    request: Request,
    _bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(BEARER)] = None,
) -> Principal:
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


WORKER_HEADER = "X-Worker-Name"
MAX_WORKER_HEADER = 200 * 4 * 3  # a 200-character name, percent-encoded UTF-8


async def lease_owner(
    principal: Annotated[Principal, Depends(get_principal)],
    x_worker_name: Annotated[
        str | None,
        Header(
            max_length=MAX_WORKER_HEADER,
            description="the worker name that claimed the run, percent-encoded UTF-8 "
            "(worker.remote.client sends it): a lease is honoured only from the token and "
            "worker name that claimed it (409 lease_lost otherwise)",
        ),
    ] = None,
) -> LeaseOwner:
    """Who quotes a lease (``queue.LeaseOwner``): the caller's token and the worker name its
    ``X-Worker-Name`` header says."""
    if x_worker_name is None:
        return LeaseOwner(principal.token_id)
    try:
        worker = unquote(x_worker_name, errors="strict")
    except UnicodeDecodeError:
        worker = None
    if worker is None or "\x00" in worker:
        raise RequestValidationError(
            [
                {
                    "type": "string_unicode" if worker is None else "string_nul",
                    "loc": ("header", WORKER_HEADER.lower()),
                    "msg": "Input should be a worker name, percent-encoded UTF-8 without NUL",
                    "input": x_worker_name[:200],
                }
            ]
        )
    return LeaseOwner(principal.token_id, worker)


DbDep = Annotated[Database, Depends(get_db)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
AnyToken = Annotated[Principal, Depends(get_principal)]
AdminToken = Annotated[Principal, Depends(require_admin)]
LeaseUser = Annotated[LeaseOwner, Depends(lease_owner)]
