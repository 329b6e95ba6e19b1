"""JSON bodies hold finite numbers, valid unicode without NUL, and nest at most ``MAX_DEPTH``
levels, or get a 422 naming the field.

Python's ``json`` (which FastAPI parses with) takes the non-JSON literals ``NaN``, ``Infinity``
and ``-Infinity`` and keeps a lone surrogate escape (``"\\ud800"``) as a string no UTF-8 encoder
accepts. Both then broke the service: a float field took ``Infinity`` (stored as null), and the
422 handler could not encode the bad value back (a 500 and a reset connection). ``StrictJson``
checks each JSON body before the app sees it and answers 422 with FastAPI's error shape
(``detail`` a list of ``{type, loc, msg, input}``), the field's path in ``loc``; ``printable``
makes any error detail encodable, for the validation handler (``server.app``).

A pure ASGI middleware behind authentication and the body limit (``server.http.gate``,
``server.http.limits``): it buffers a body the route would buffer anyway (a JSON body is parsed
whole) and replays it. The check costs one extra parse; the walk for the field's path runs only when
the parse met a non-finite literal or the raw body holds a surrogate or NUL escape.

Nesting is bounded before any parse (``nesting_depth``: one linear scan of the raw body, strings
skipped): Python's parser takes nearly a thousand levels, but every recursive step after it (the
validation handler's encoding of the echoed input, ``jsonable_encoder``) meets the recursion
limit far sooner, and a ``RecursionError`` there is a 500 (or a reset connection). No body the
service takes nests more than a few levels (a completion report: 7), so ``MAX_DEPTH`` leaves
ample room. A NUL is refused in every string and key: PostgreSQL text cannot hold one, and
SQLite would store what PostgreSQL refuses, so both backends answer the same 422.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from typing import Any

import numpy as np

from server.http.asgi import Message, Receive, Scope, Send, send_json

SURROGATE_ESCAPE = re.compile(rb"\\u(?:[dD][89a-fA-F]|0000)", re.ASCII)  # or a NUL escape
BIG_EXPONENT = re.compile(rb"[eE][+]?0*[0-9]{3,}")  # a number that may overflow to inf
JSON_TYPES = ("application/json",)
MAX_DEPTH = 64
"""The deepest nesting of arrays and objects a JSON body may have (``[[1]]`` is 2): deeper is a
422 ``json_depth`` before the body is parsed."""
ESCAPE = re.compile(rb"\\.", re.DOTALL)  # a backslash and the character it escapes
NOT_STRUCTURE = bytes(b for b in range(256) if b not in b'"[]{}')
# A string once only quotes and brackets are left; an unterminated one runs to the end (every
# match attempt succeeds: no rescan from each later quote, the pass stays linear).
STRING = re.compile(rb'"[^"]*(?:"|\Z)')


class _NonFinite:
    """Stands for a ``NaN``/``Infinity`` literal in the parsed body, so the walk can find it."""

    def __init__(self, literal: str) -> None:
        self.literal = literal


def _problem(value: Any) -> tuple[list[Any], str, str, str] | None:
    """The first bad value of a parsed body: (path, error type, message, input shown)."""
    stack: list[tuple[list[Any], Any]] = [([], value)]
    while stack:
        path, v = stack.pop()
        if isinstance(v, _NonFinite):
            return (
                path,
                "finite_number",
                "Input should be a finite number (NaN and Infinity are not JSON)",
                v.literal,
            )
        if isinstance(v, str):
            if not _encodable(v):
                return (
                    path,
                    "string_unicode",
                    "Input should be valid unicode (a lone surrogate)",
                    printable(v),
                )
            if "\x00" in v:
                return (path, "string_nul", "Input should not contain the NUL character", v)
        elif isinstance(v, dict):
            for k, item in reversed(list(v.items())):
                if not _encodable(k):
                    return (
                        [*path, printable(k)],
                        "string_unicode",
                        "Keys should be valid unicode (a lone surrogate)",
                        printable(k),
                    )
                if "\x00" in k:
                    return (
                        [*path, k],
                        "string_nul",
                        "Keys should not contain the NUL character",
                        k,
                    )
                stack.append(([*path, k], item))
        elif isinstance(v, list):
            stack.extend(([*path, i], item) for i, item in reversed(list(enumerate(v))))
    return None


def _encodable(s: str) -> bool:
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def nesting_depth(body: bytes) -> int:
    """The deepest nesting of brackets in ``body`` outside its JSON strings, in linear passes:
    escapes dropped (so that no escaped quote ends a string), then everything but quotes and
    brackets, then the strings; the brackets left count +1 and -1. A body that is not JSON
    gets some number: the parser refuses it anyway."""
    structure = ESCAPE.sub(b"", body).translate(None, NOT_STRUCTURE)
    brackets = STRING.sub(b"", structure)
    if not brackets:
        return 0
    codes = np.frombuffer(brackets, dtype=np.uint8)
    steps = np.where((codes == ord("[")) | (codes == ord("{")), 1, -1)
    return int(np.cumsum(steps).max())


def check_body(body: bytes) -> dict[str, Any] | None:
    """The 422 error for a JSON ``body`` nested more than ``MAX_DEPTH`` levels deep, holding a
    non-finite number, a lone surrogate, a NUL character or bytes that are not UTF-8; None when
    it has none (or is not JSON at all: the app says so)."""
    found_constant = False

    def constant(literal: str) -> _NonFinite:
        nonlocal found_constant
        found_constant = True
        return _NonFinite(literal)

    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        return _error(["body"], "utf8", f"The body is not UTF-8 (byte {exc.start})", None)
    # The common case first: too few brackets to nest too deeply.
    opening = body.count(b"[") + body.count(b"{")
    depth = nesting_depth(body) if opening > MAX_DEPTH else 0
    if depth > MAX_DEPTH:
        return _error(
            ["body"],
            "json_depth",
            f"The body nests {depth} levels deep; at most {MAX_DEPTH} are accepted",
            None,
        )

    def number(literal: str) -> float | _NonFinite:
        value = float(literal)
        return value if math.isfinite(value) else constant(literal)  # 1e999 overflows to inf

    big_exponent = BIG_EXPONENT.search(body) is not None
    try:
        parsed = json.loads(
            text, parse_constant=constant, parse_float=number if big_exponent else None
        )
    except ValueError:
        return None  # malformed: FastAPI answers its own 422 with the position
    except RecursionError:  # "[[[[..." deeper than the parser's stack: not a 500
        return _error(["body"], "json_depth", "The body is nested too deeply", None)
    if not found_constant and not SURROGATE_ESCAPE.search(body):
        return None  # the common case: nothing to look for
    problem = _problem(parsed)
    if problem is None:
        return None
    path, kind, msg, shown = problem
    return _error(["body", *path], kind, msg, shown)


def _error(loc: list[Any], kind: str, msg: str, shown: str | None) -> dict[str, Any]:
    return {"detail": [{"type": kind, "loc": loc, "msg": msg, "input": shown}], "code": "invalid"}


def printable(value: Any) -> Any:
    """``value`` with every non-finite float made a string and every string or byte string made
    encodable (lone surrogates and undecodable bytes escaped): an error detail that always
    renders as JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, str):
        return value if _encodable(value) else value.encode("utf-8", "backslashreplace").decode()
    if isinstance(value, bytes | bytearray):  # a body of another content type, as received
        return bytes(value).decode("utf-8", "backslashreplace")
    if isinstance(value, dict):
        return {printable(k): printable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [printable(v) for v in value]
    return value


ECHO_DEPTH = 4  # levels of a refused input a validation error shows back
ECHO_ITEMS = 20  # items of each list or object shown
ECHO_CHARS = 200  # characters of each string shown
CUT = "..."


def echo(value: Any, depth: int = ECHO_DEPTH) -> Any:
    """``value`` made ``printable`` and cut to ``depth`` levels, ``ECHO_ITEMS`` items per level
    and ``ECHO_CHARS`` characters per string (the rest replaced by ``CUT``): what a validation
    error shows of the input it refuses. The input may nest as deeply as ``MAX_DEPTH`` and be
    megabytes long; the error only has to show where it went wrong, and its encoding
    (``jsonable_encoder``, recursive) stays a few levels deep whatever was sent."""
    if isinstance(value, bytes | bytearray | str):
        text = printable(value)
        return text if len(text) <= ECHO_CHARS else text[:ECHO_CHARS] + CUT
    if isinstance(value, dict | list | tuple):
        if depth <= 0:
            return CUT
        more = len(value) - ECHO_ITEMS
        if isinstance(value, dict):
            shown = itertools.islice(value.items(), ECHO_ITEMS)
            out: dict[Any, Any] = {echo(str(k), 0): echo(v, depth - 1) for k, v in shown}
            if more > 0:
                out[CUT] = f"{more} more"
            return out
        listed = [echo(v, depth - 1) for v in itertools.islice(value, ECHO_ITEMS)]
        return [*listed, CUT] if more > 0 else listed
    return printable(value)


def _json_kind(scope: Scope) -> str | None:
    """``"json"`` when the content type says JSON, ``"unsaid"`` when there is none (FastAPI
    parses such a body as JSON for a route taking a model, and the upload route reads it raw),
    None otherwise."""
    for name, value in scope.get("headers", []):
        if name == b"content-type":
            kind = value.split(b";", 1)[0].strip().lower().decode("latin-1")
            return "json" if kind in JSON_TYPES or kind.endswith("+json") else None
    return "unsaid"


class StrictJson:
    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = _json_kind(scope) if scope["type"] == "http" else None
        if kind is None or scope["method"] in ("GET", "HEAD"):
            await self.app(scope, receive, send)
            return
        chunks: list[bytes] = []
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return  # the client went away (or the body limit cut it off)
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        error = check_body(body) if body else None
        if error is not None and kind == "unsaid" and error["detail"][0]["type"] == "utf8":
            error = None  # not text, and not said to be JSON: a binary upload, the route decides
        if error is not None:
            await send_json(send, 422, error)
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)
