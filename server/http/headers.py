"""Security headers on every response, and HEAD answered wherever GET is.

The headers (``SECURITY_HEADERS``): a Content-Security-Policy that loads scripts, styles and
data from the server itself only and forbids framing (``frame-ancestors 'none'``, with
``X-Frame-Options: DENY`` for older browsers), ``X-Content-Type-Options: nosniff`` (an export
is never run as a script), ``Referrer-Policy: no-referrer`` (no URL leaves for another site).
The dashboard needs nothing more: its pages load their scripts and styles from ``/static`` and
put data in the DOM from JS (its one inline ``<script>`` holds JSON, which CSP does not run).
The API documentation pages (``DOCS_PATHS``) run the vendored Swagger UI and ReDoc from
``/static`` with an external start-up script, like every page; their bundles inject style tags
and ReDoc runs a web worker from a ``blob:`` URL, so they get ``DOCS_CSP``, which allows just
those two (scripts stay ``'self'`` only).

HEAD: FastAPI's routes list GET only, so HEAD got 405. This middleware runs a HEAD as a GET and
sends its status and headers (``Content-Length`` included) without the body.

The outermost middleware: every answer of the app and of the other middlewares passes through
it (``server.app`` adds the headers to the 500 of an unexpected error too, which Starlette sends
from outside every middleware).
"""

from __future__ import annotations

from typing import Any

from server.http.asgi import Message, Receive, Scope, Send

CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; "
    "frame-ancestors 'none'"
)
DOCS_PATHS = frozenset({"/docs", "/redoc"})
DOCS_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data:; font-src 'self' data:; worker-src 'self' blob:; connect-src 'self'; "
    "object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
)
SECURITY_HEADERS: dict[str, str] = {
    "Content-Security-Policy": CSP,
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "X-Frame-Options": "DENY",
}


def security_headers(path: str) -> dict[str, str]:
    if path in DOCS_PATHS:
        return {**SECURITY_HEADERS, "Content-Security-Policy": DOCS_CSP}
    return SECURITY_HEADERS


class SecurityHeaders:
    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        extra = [
            (k.lower().encode(), v.encode())
            for k, v in security_headers(scope.get("path", "")).items()
        ]
        head = scope["method"] == "HEAD"

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                have = {k.lower() for k, _ in message.get("headers", [])}
                headers = [*message.get("headers", []), *(h for h in extra if h[0] not in have)]
                message = {**message, "headers": headers}
            elif head and message["type"] == "http.response.body":
                if message.get("more_body", False):
                    return  # the body of a HEAD is not sent; its end is
                message = {**message, "body": b""}
            await send(message)

        inner = {**scope, "method": "GET"} if head else scope
        await self.app(inner, receive, send_with_headers)
