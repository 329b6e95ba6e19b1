"""The text of a request outside its body (the path, the query, the headers) is valid UTF-8
without NUL, or the request gets a 422 naming the field.

A NUL character reaching the database is refused by PostgreSQL's driver (and stored by SQLite):
the database layer maps a driver's refusal to 503 "database unavailable", a false outage signal
that a worker's retry-on-5xx logic keeps retrying, and the answer differs between backends. A
percent-encoded lone surrogate (``%ED%A0%80``) or stray byte is not UTF-8 either: Starlette
decodes it to replacement characters, so the route sees other text than was sent. Both are bad
input, refused here before any route (or the database) sees them, the same on every backend;
the body's strings get the same check in ``server.http.strict_json``.

A pure ASGI middleware behind authentication (``server.http.gate``): its answer is FastAPI's error
shape (``detail`` a list of ``{type, loc, msg, input}``), ``loc`` ``["query", name]``,
``["header", name]`` or ``["path"]`` (the path is checked before routing, so before its
parameters have names). A refused request's body is read and dropped, never buffered
(``server.http.asgi.drain``), so the client reads the answer instead of a reset.
"""

from __future__ import annotations

from typing import Any
from urllib.parse import unquote_to_bytes

from server.http.asgi import Receive, Scope, Send, drain, send_json
from server.http.strict_json import echo

NUL = "\x00"
OPAQUE_HEADERS = frozenset({b"cookie"})
"""Headers whose bytes are not checked for UTF-8: the browser sends every cookie of the host
(other applications' too); the one the service reads is an ASCII token."""


def _decoded(raw: bytes) -> str | None:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return None


def _refusal(loc: list[Any], text: str | None, raw: bytes) -> dict[str, Any] | None:
    """The error for one field (``text`` its strict decoding, None when not UTF-8), or None."""
    if text is None:
        return {
            "type": "string_unicode",
            "loc": loc,
            "msg": "Input should be valid UTF-8 (a lone surrogate or a stray byte)",
            "input": echo(raw.decode("utf-8", "replace")),
        }
    if NUL in text:
        return {
            "type": "string_nul",
            "loc": loc,
            "msg": "Input should not contain the NUL character",
            "input": echo(text),
        }
    return None


def query_problem(query: bytes) -> dict[str, Any] | None:
    """The first query parameter, name or value, that is not UTF-8 or holds a NUL."""
    for pair in query.split(b"&"):
        if not pair:
            continue
        raw_name, _, raw_value = pair.partition(b"=")
        name_bytes = unquote_to_bytes(raw_name.replace(b"+", b" "))
        value_bytes = unquote_to_bytes(raw_value.replace(b"+", b" "))
        name = _decoded(name_bytes)
        shown = name if name is not None else name_bytes.decode("utf-8", "replace")
        for text, raw in ((name, name_bytes), (_decoded(value_bytes), value_bytes)):
            error = _refusal(["query", echo(shown)], text, raw)
            if error is not None:
                return error
    return None


def path_problem(scope: Scope) -> dict[str, Any] | None:
    raw = scope.get("raw_path") or scope.get("path", "").encode("utf-8", "surrogateescape")
    decoded = unquote_to_bytes(raw)
    return _refusal(["path"], _decoded(decoded), decoded)


def header_problem(scope: Scope) -> dict[str, Any] | None:
    for name, value in scope.get("headers", []):
        if name in OPAQUE_HEADERS:
            continue
        error = _refusal(["header", name.decode("latin-1")], _decoded(value), value)
        if error is not None:
            return error
    return None


def check_request(scope: Scope) -> dict[str, Any] | None:
    """The 422 body for a request whose path, query or headers hold text that is not UTF-8 or
    holds a NUL; None when they are clean."""
    error = (
        path_problem(scope)
        or query_problem(scope.get("query_string", b""))
        or header_problem(scope)
    )
    return None if error is None else {"detail": [error], "code": "invalid"}


class StrictText:
    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            error = check_request(scope)
            if error is not None:
                await drain(scope, receive)
                await send_json(send, 422, error)
                return
        await self.app(scope, receive, send)
