"""The application factory: ``create_app(settings)`` opens the database and wires the routes.

Opening the database upgrades its schema (``settings.auto_upgrade``, under a lock) or refuses an
out-of-date one with the command that fixes it. A background thread expires lost leases. Every
``ServiceError`` becomes its status code with ``{"detail", "code"}``; anything else is logged and
answered 500 with a generic message.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from server import queue
from server.api.routes import checkpoints, experiments, health, runs, workers
from server.db import migrate
from server.db.engine import make_engine
from server.db.session import Database
from server.errors import ServiceError
from server.limits import BodyLimit
from server.schemas.common import ERROR_RESPONSES
from server.settings import Settings
from webui.install import install as install_dashboard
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
    db = db or open_database(settings)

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

    app = FastAPI(
        title="impb-lab",
        version=PACKAGE_VERSION,
        description="Queue, run and compare IM-PB robot-learning experiments.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.db = db

    @app.exception_handler(ServiceError)
    async def _service_error(_request: Request, exc: ServiceError) -> JSONResponse:
        return JSONResponse({"detail": exc.message, "code": exc.code}, status_code=exc.status_code)

    @app.exception_handler(Exception)
    async def _unexpected(_request: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error", exc_info=exc)
        return JSONResponse({"detail": "internal error", "code": "internal"}, status_code=500)

    for module in (health, runs, experiments, workers, checkpoints):
        app.include_router(module.router, prefix="/api", responses=ERROR_RESPONSES)

    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)

    # The dashboard: pages (``/`` also takes the ``?token=`` login link), its JSON, static files.
    install_dashboard(app)

    return app


def app_from_env() -> FastAPI:
    """For ``uvicorn --factory server.app:app_from_env`` (e.g. ``--workers 2`` on PostgreSQL):
    settings from the ``IMPB_*`` environment, the data directory's first token made."""
    from server.auth import ensure_first_token

    settings = Settings.from_env()
    db = open_database(settings)
    ensure_first_token(db, settings.token_file)
    return create_app(settings, db)
