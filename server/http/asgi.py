"""What the service's pure ASGI middlewares share: the types, a JSON answer, draining a body.

The middlewares (``server.http.headers``, ``server.http.gate``, ``server.http.limits``,
``server.http.strict_json``) work on the raw ASGI messages, below FastAPI's routing, so that each
acts before any body is read and covers every route, including those added later.
"""

from __future__ import annotations

import json
from collections.abc import Awaitable, Callable, Iterable
from typing import Any

Scope = dict[str, Any]
Message = dict[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]

DRAIN_BYTES = 256 * 1024 * 1024  # past this, a refused body is cut off (the client sees a reset)


async def send_json(
    send: Send,
    status: int,
    payload: dict[str, Any],
    headers: Iterable[tuple[bytes, bytes]] = (),
    close: bool = False,
) -> None:
    body = json.dumps(payload).encode()
    head = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
        *headers,
    ]
    if close:
        head.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": head})
    await send({"type": "http.response.body", "body": body})


def header(scope: Scope, name: bytes) -> bytes | None:
    for key, value in scope.get("headers", []):
        if key == name:
            return value
    return None


def declared_length(scope: Scope) -> int | None:
    value = header(scope, b"content-length")
    if value is None:
        return None
    try:
        return int(value)
    except ValueError:
        return None


async def drain(scope: Scope, receive: Receive, limit: int = DRAIN_BYTES) -> None:
    """Read and drop the request's body (at most ``limit`` bytes, never more than one message
    in memory) before answering: a client still sending when the server closes gets a
    connection reset instead of the answer. A client that asked ``Expect: 100-continue`` has
    sent nothing yet: it gets the answer at once, and no invitation to send."""
    if (header(scope, b"expect") or b"").lower() == b"100-continue":
        return
    left = limit
    while left > 0:
        message = await receive()
        if message["type"] != "http.request":
            return
        left -= len(message.get("body", b""))
        if not message.get("more_body", False):
            return
