"""404s that fit the caller: a page for a browser's address, JSON under ``/api``.

Starlette answers an unknown path with a bare JSON ``{"detail": "Not Found"}``; a person who
followed a stale link deserves a page with the way back, a script keeps its JSON."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.responses import Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from webui.pages import not_found_page

JSON_PREFIXES = ("/api/", "/openapi.json", "/static/", "/plugins/")


def wants_page(request: Request) -> bool:
    path = request.url.path
    if path == "/api" or path.startswith(JSON_PREFIXES):
        return False
    return request.method in ("GET", "HEAD")


def install(app: FastAPI) -> None:
    async def handler(request: Request, exc: StarletteHTTPException) -> Response:
        if exc.status_code == 404 and wants_page(request):
            return not_found_page(request, f"the page {request.url.path}")
        return await http_exception_handler(request, exc)

    app.add_exception_handler(StarletteHTTPException, handler)  # type: ignore[arg-type]
