"""Request-size limits per route: a body over its route's limit is answered 413.

Two limits (``server.settings``): ``max_body_bytes`` (64 MiB) for the routes that carry a run's
data, and ``max_small_body_bytes`` (1 MiB) for every other request, so that a JSON route is never
made to buffer and parse tens of megabytes. The large routes are listed here (``LARGE_BODY``,
matched on the path before routing):

- the episode upload ``PUT /api/worker/runs/{id}/episodes/{seq}`` (a batch of 500 records is
  about 0.5 MB; a worker's batches are bounded by its ``--batch-size``);
- the completion report ``POST /api/worker/runs/{id}/complete``: its interest regions grow with
  the run (one entry per leaf of the interest tree: a 25,000-iteration run with
  ``split_threshold = 2`` holds tens of thousands of leaves, several MB).

A run's state ``PUT /api/worker/runs/{id}/checkpoint/state`` has a limit of its own,
``max_state_bytes`` (4 GiB; IM-PB's is ~750 MB at 1,000,000 iterations), and its route
stores it as it arrives (``server.stores.run_states``), never buffering it whole.

A pure ASGI middleware behind authentication (``server.http.gate``: nobody is read for before their
token is checked). A body declaring a ``Content-Length`` over the limit is refused without being
buffered (read and dropped, so the client gets the answer, not a reset); a chunked one is counted
as it arrives and cut off at the limit. Nothing over the limit is ever kept.
"""

from __future__ import annotations

import re
from typing import Any

from server.http.asgi import (
    DRAIN_BYTES,
    Message,
    Receive,
    Scope,
    Send,
    declared_length,
    drain,
    send_json,
)

LARGE_BODY = (
    re.compile(r"^/api/worker/runs/[^/]+/episodes/[^/]+/?$"),
    re.compile(r"^/api/worker/runs/[^/]+/complete/?$"),
)


STATE_BODY = re.compile(r"^/api/worker/runs/[^/]+/checkpoint/state/?$")


def is_large_route(path: str) -> bool:
    return any(p.match(path) for p in LARGE_BODY)


class BodyLimit:
    def __init__(
        self,
        app: Any,
        max_bytes: int,
        max_small_bytes: int | None = None,
        max_state_bytes: int | None = None,
    ) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.max_small_bytes = max_bytes if max_small_bytes is None else max_small_bytes
        self.max_state_bytes = max_bytes if max_state_bytes is None else max_state_bytes

    def limit_for(self, path: str) -> tuple[int, str]:
        """The limit of ``path`` and the setting that fixes it."""
        if STATE_BODY.match(path):
            return self.max_state_bytes, "IMPB_MAX_STATE_BYTES"
        if is_large_route(path):
            return self.max_bytes, "IMPB_MAX_BODY_BYTES"
        return min(self.max_small_bytes, self.max_bytes), "IMPB_MAX_SMALL_BODY_BYTES"

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit, setting = self.limit_for(scope.get("path", ""))
        declared = declared_length(scope)
        if declared is not None and declared > limit:
            await drain(scope, receive, min(declared, DRAIN_BYTES))
            await self._refuse(send, declared, limit, setting)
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
                if seen > limit:
                    # Answer now and tell the app the client went away: whatever it sends
                    # afterwards (its own error for a cut body) is dropped.
                    refused = True
                    if message.get("more_body", False):
                        await drain(scope, receive, DRAIN_BYTES)
                    if not started:
                        await self._refuse(send, -1, limit, setting)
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

    async def _refuse(self, send: Send, size: int, limit: int, setting: str) -> None:
        what = f"{size} bytes" if size >= 0 else "more bytes"
        detail = f"body: {what} than this route accepts (at most {limit}, {setting})"
        await send_json(send, 413, {"detail": detail, "code": "too_large"}, close=True)
