"""Authentication before the body: an API request without a valid token is answered 401 before
a byte of its body is read or parsed.

FastAPI resolves a route's body before its dependencies, so the token check of
``server.api.deps`` alone came after reading and parsing whatever an anonymous client sent (a
60 MB JSON body cost seconds and half a gigabyte before its 401; malformed JSON got a 422). This
pure ASGI middleware, outside the body limit and the JSON check, looks the token up first with
``server.auth.authenticate`` (the same lookup, cache and checks as the routes': the token from
``Authorization: Bearer`` or the dashboard's cookie, as ``deps.request_token`` finds it) and
answers every ``/api/`` path but ``PUBLIC_API`` with the service's own error when it fails. The
routes still depend on ``get_principal`` for the scope; that second lookup hits the cache.

A refused body is read and dropped (``server.asgi.drain``: never buffered, bounded), so the
client reads its 401 instead of a reset; one that sent ``Expect: 100-continue`` is answered
before it sends anything. The dashboard's pages are public shells (no body, no data) and are
not gated here.
"""

from __future__ import annotations

from typing import Any

from starlette.concurrency import run_in_threadpool
from starlette.requests import Request

from server.api.deps import request_token
from server.asgi import Receive, Scope, Send, drain, send_json
from server.auth import authenticate, cached
from server.db.session import Database
from server.errors import ServiceError

PUBLIC_API = frozenset({"/api/health"})


def needs_token(path: str) -> bool:
    return path.startswith("/api/") and path.rstrip("/") not in PUBLIC_API


class AuthGate:
    def __init__(self, app: Any, db: Database) -> None:
        self.app = app
        self.db = db

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not needs_token(scope.get("path", "")):
            await self.app(scope, receive, send)
            return
        try:
            token = request_token(Request(scope))
            if not token or cached(self.db, token) is None:
                await run_in_threadpool(authenticate, self.db, token)
        except ServiceError as exc:
            await drain(scope, receive)
            headers = [(b"www-authenticate", b"Bearer")] if exc.status_code == 401 else []
            await send_json(
                send, exc.status_code, {"detail": exc.message, "code": exc.code}, headers
            )
            return
        await self.app(scope, receive, send)
