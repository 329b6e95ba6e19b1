"""The request-size limit: a body larger than ``Settings.max_body_bytes`` is answered 413.

A pure ASGI middleware, so it covers every route (the API, the dashboard's JSON, uploads) and
both kinds of body: one that declares a ``Content-Length`` over the limit is refused without
being buffered (it is read and dropped, so the client gets the answer, not a reset); a chunked
one is counted as it arrives and cut off at the limit. Nothing over the limit is ever kept.
"""

from __future__ import annotations

import json
from typing import Any

DRAIN_BYTES = 256 * 1024 * 1024  # past this, a refused body is cut off (the client sees a reset)
Scope = dict[str, Any]
Message = dict[str, Any]


class BodyLimit:
    def __init__(self, app: Any, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > self.max_bytes:
                    await self._drain(receive, declared)
                    await self._refuse(send, declared)
                    return
        seen = 0
        started = refused = False

        async def counting_receive() -> Message:
            nonlocal seen, refused
            if refused:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    # Answer now and tell the app the client went away: whatever it sends
                    # afterwards (its own error for a cut body) is dropped.
                    refused = True
                    if message.get("more_body", False):
                        await self._drain(receive, DRAIN_BYTES)
                    if not started:
                        await self._refuse(send, -1)
                    return {"type": "http.disconnect"}
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if refused:
                return
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counting_receive, tracking_send)
        except Exception:
            if not refused:
                raise

    async def _drain(self, receive: Any, declared: int) -> None:
        """Read and drop the body (up to ``DRAIN_BYTES``) before answering: a client still
        sending when the server closes gets a connection reset instead of the 413."""
        left = min(declared, DRAIN_BYTES)
        while left > 0:
            message = await receive()
            if message["type"] != "http.request":
                return
            left -= len(message.get("body", b""))
            if not message.get("more_body", False):
                return

    async def _refuse(self, send: Any, size: int) -> None:
        body = json.dumps(
            {
                "detail": f"body: {f'{size} bytes' if size >= 0 else 'more bytes'} than the "
                f"server accepts (at most {self.max_bytes}, IMPB_MAX_BODY_BYTES)",
                "code": "too_large",
            }
        ).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                    (b"connection", b"close"),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})
