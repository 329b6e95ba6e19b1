"""The application factory: ``create_app(settings)`` opens the database and wires the routes.

Opening the database upgrades its schema (``settings.auto_upgrade``, under a lock) or refuses an
out-of-date one with the command that fixes it. A background thread expires lost leases. Every
``ServiceError`` becomes its status code with ``{"detail", "code"}``; anything else is logged and
answered 500 with a generic message. What every request passes before a route sees it (the
security headers, the token, the body's size, its JSON) is in the middlewares added last.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager, asynccontextmanager
from importlib.metadata import entry_points

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from server.api.deps import get_principal
from server.api.routes import (
    checkpoints,
    compare,
    experiments,
    health,
    login_codes,
    plugins,
    run_logs,
    runs,
    tokens,
    workers,
)
from server.db import migrate
from server.db.engine import make_engine
from server.db.session import Database
from server.errors import ServiceError
from server.http.gate import AuthGate
from server.http.headers import SecurityHeaders, security_headers
from server.http.limits import BodyLimit
from server.http.strict_json import StrictJson, echo, printable
from server.http.strict_text import StrictText
from server.schemas.common import ERROR_RESPONSES
from server.settings import Settings
from server.stores import queue
from worker.protocol import PACKAGE_VERSION

log = logging.getLogger("impb.server")


def open_database(settings: Settings) -> Database:
    """The database of ``settings``, its schema at the code's head (or ``SchemaOutOfDate``)."""
    engine = make_engine(settings.database_url)
    try:
        if settings.auto_upgrade:
            migrate.upgrade(engine)
        migrate.check(engine)
    except BaseException:
        engine.dispose()
        raise
    return Database(engine)


def _reaper(db: Database, interval: float, stop: threading.Event) -> None:
    while not stop.wait(interval):
        try:
            queue.reap(db)
        except ServiceError as exc:  # a locked database now is retried next round
            log.warning("lease sweep: %s", exc.message)


def create_app(settings: Settings, db: Database | None = None) -> FastAPI:
    """The service on ``db`` (opened from ``settings`` when not given): its routes, middleware
    and error handlers, and the front ends of the ``impb.apps`` entry points."""
    db = db or open_database(settings)
    app = FastAPI(
        title="impb-lab",
        version=PACKAGE_VERSION,
        description="Queue, run and compare IM-PB robot-learning experiments.",
        lifespan=_lifespan(settings, db),
        docs_url=None,  # the dashboard serves /docs and /redoc from vendored files (webui)
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.db = db
    _add_error_handlers(app)

    for module in (
        health,
        runs,
        experiments,
        workers,
        run_logs,
        tokens,
        login_codes,
        compare,
        checkpoints,
        plugins,
    ):
        app.include_router(module.router, prefix="/api", responses=ERROR_RESPONSES)

    # Outermost last: headers and HEAD, then the token checked, then the text of the path, query
    # and headers, then the body's size, then its JSON; only then does a route read it
    # (server.http.headers, .gate, .strict_text, .limits, .strict_json).
    app.add_middleware(StrictJson)
    app.add_middleware(
        BodyLimit,
        max_bytes=settings.max_body_bytes,
        max_small_bytes=settings.max_small_body_bytes,
        max_state_bytes=settings.max_state_bytes,
    )
    app.add_middleware(StrictText)
    app.add_middleware(AuthGate, check=get_principal)
    app.add_middleware(SecurityHeaders)

    # The dashboard (``webui``: pages, ``/login``, its JSON, static files) and any other front end
    # installs itself through the ``impb.apps`` entry points: it imports the server's deps, and
    # the server never imports it back.
    for ep in entry_points(group="impb.apps"):
        ep.load()(app)

    return app


def _lifespan(
    settings: Settings, db: Database
) -> Callable[[FastAPI], AbstractAsyncContextManager[None]]:
    """The app's lifespan: the lease sweep at start, then the background reaper until the end."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        stop = threading.Event()
        try:
            queue.reap(db)  # leases that expired while the server was down
        except ServiceError as exc:  # a locked database now: the background sweep retries
            log.warning("lease sweep at start: %s", exc.message)
        thread = threading.Thread(
            target=_reaper, args=(db, settings.reap_interval, stop), daemon=True, name="reaper"
        )
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join(timeout=5)

    return lifespan


def _add_error_handlers(app: FastAPI) -> None:
    """Every error as JSON ``{"detail", "code"}``: service errors, invalid requests, the rest."""

    @app.exception_handler(ServiceError)
    async def _service_error(_request: Request, exc: ServiceError) -> JSONResponse:
        return JSONResponse({"detail": exc.message, "code": exc.code}, status_code=exc.status_code)

    @app.exception_handler(RequestValidationError)
    async def _invalid(_request: Request, exc: RequestValidationError) -> JSONResponse:
        # FastAPI's own handler fails on a value JSON cannot encode (NaN, a lone surrogate,
        # the undecodable bytes of a body sent as text/plain): each is made printable first,
        # and the input shown back is cut to a few levels and items (``echo``), so that its
        # encoding never recurses as deep as the body nests nor grows with its size.
        errors = [{**e, "input": echo(e["input"])} if "input" in e else e for e in exc.errors()]
        detail = printable(jsonable_encoder(printable(errors)))
        return JSONResponse({"detail": detail, "code": "invalid"}, status_code=422)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error", exc_info=exc)
        # Sent from outside every middleware (Starlette's ServerErrorMiddleware): the security
        # headers are added here.
        return JSONResponse(
            {"detail": "internal error", "code": "internal"},
            status_code=500,
            headers=security_headers(request.url.path),
        )


def app_from_env() -> FastAPI:
    """For ``uvicorn --factory server.app:app_from_env`` (e.g. ``--workers 2`` on PostgreSQL):
    settings from the ``IMPB_*`` environment, the data directory's first token made."""
    from server.stores.auth import ensure_first_token

    settings = Settings.from_env()
    db = open_database(settings)
    ensure_first_token(db, settings.token_file)
    return create_app(settings, db)
