"""One call wiring the whole dashboard into the server's app."""

from __future__ import annotations

from fastapi import FastAPI

from server.schemas.common import ERROR_RESPONSES
from webui import assets, not_found, plugin_views
from webui.api import api_router
from webui.login import QueryTokenRefusal
from webui.login import router as login_router
from webui.pages import router


def install(app: FastAPI) -> None:
    """Pages at ``/``, ``/login``, ``/logged-out``, ``/runs``, ``/launch``, ``/experiments/{id}``,
    ``/runs/{id}``, the API reference at ``/docs`` and ``/redoc``; ``POST /logout``; the
    dashboard's JSON under ``/api``; static files under ``/static``; each world's
    dashboard view at ``/plugins/worlds/{name}/view.js``; 404 pages for unknown pages
    (JSON under ``/api``)."""
    app.include_router(api_router, prefix="/api", responses=ERROR_RESPONSES)
    app.include_router(router)
    app.include_router(login_router)
    app.include_router(plugin_views.router)
    app.add_middleware(QueryTokenRefusal)  # ``?token=`` on any page: refused, never checked
    assets.mount(app)
    not_found.install(app)
