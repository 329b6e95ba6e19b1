"""Authentication before the body: an API request without a valid token is answered 401 before
a byte of its body is read or parsed.

FastAPI resolves a route's body before its dependencies, so the token check of
``server.api.deps`` alone came after reading and parsing whatever an anonymous client sent (a
60 MB JSON body cost seconds and half a gigabyte before its 401; malformed JSON got a 422). This
pure ASGI middleware, outside the body limit and the JSON check, looks the token up first with
the ``check`` the app factory hands it, ``server.api.deps.get_principal`` (the same lookup, cache
and checks as the routes': the token from ``Authorization: Bearer`` or the dashboard's cookie)
and answers every ``/api/`` path but ``PUBLIC_API`` with the service's own error when it fails. The
routes still depend on ``get_principal`` for the scope; that second lookup hits the cache. The
check is handed in, not imported, so the plumbing imports no store.

A refused body is read and dropped (``server.http.asgi.drain``: never buffered, bounded), so the
client reads its 401 instead of a reset; one that sent ``Expect: 100-continue`` is answered
before it sends anything. The dashboard's pages are public shells (no body, no data) and are
not gated here.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Any

from starlette.requests import Request

from server.errors import ServiceError
from server.http.asgi import Receive, Scope, Send, drain, send_json

PUBLIC_API = frozenset({"/api/health"})


def needs_token(path: str) -> bool:
    return path.startswith("/api/") and path.rstrip("/") not in PUBLIC_API


class AuthGate:
    def __init__(self, app: Any, check: Callable[[Request], Awaitable[object]]) -> None:
        self.app = app
        self.check = check  # raises the service's error for a missing or refused token

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not needs_token(scope.get("path", "")):
            await self.app(scope, receive, send)
            return
        try:
            await self.check(Request(scope))
        except ServiceError as exc:
            await drain(scope, receive)
            headers = [(b"www-authenticate", b"Bearer")] if exc.status_code == 401 else []
            await send_json(
                send, exc.status_code, {"detail": exc.message, "code": exc.code}, headers
            )
            return
        await self.app(scope, receive, send)
