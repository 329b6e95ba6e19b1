"""Fixtures shared by the server and worker-loop tests: databases, apps, a live uvicorn server.

Every database test runs on SQLite (a real file in ``tmp_path``) and, when
``IMPB_TEST_POSTGRES_URL`` names a PostgreSQL, on PostgreSQL too: the session makes a fresh
uniquely named database (dropped at the end) and each test gets its own schema in it.
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from server.app import create_app, open_database  # noqa: E402
from server.auth import create_token  # noqa: E402
from server.db.session import Database  # noqa: E402
from server.settings import Settings  # noqa: E402

PG_ENV = "IMPB_TEST_POSTGRES_URL"
BACKENDS = ["sqlite", "postgresql"]


@pytest.fixture(scope="session")
def pg_database() -> Iterator[str | None]:
    """A fresh PostgreSQL database for this session (None without ``$IMPB_TEST_POSTGRES_URL``)."""
    base = os.environ.get(PG_ENV)
    if not base:
        yield None
        return
    name = f"impb_test_{uuid.uuid4().hex[:12]}"
    admin = create_engine(base, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield make_url(base).set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@pytest.fixture(params=BACKENDS)
def db_url(
    request: pytest.FixtureRequest, tmp_path: Path, pg_database: str | None
) -> Iterator[str]:
    """A database URL with an empty schema: a SQLite file, or a fresh PostgreSQL schema."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'impb.sqlite3'}"
        return
    if pg_database is None:
        pytest.skip(f"PostgreSQL: set {PG_ENV}")
    schema = f"t_{uuid.uuid4().hex[:10]}"
    engine = create_engine(pg_database, isolation_level="AUTOCOMMIT")
    with engine.connect() as conn:
        conn.execute(text(f'CREATE SCHEMA "{schema}"'))
    url = make_url(pg_database).update_query_dict({"options": f"-csearch_path={schema}"})
    try:
        yield url.render_as_string(hide_password=False)
    finally:
        with engine.connect() as conn:
            conn.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        engine.dispose()


@pytest.fixture
def settings(db_url: str, tmp_path: Path) -> Settings:
    return Settings(
        data_dir=tmp_path / "data",
        database_url=db_url,
        lease_seconds=30,
        max_attempts=2,
        reap_interval=0.2,
    )


@pytest.fixture
def db(settings: Settings) -> Iterator[Database]:
    database = open_database(settings)
    yield database
    database.dispose()


@pytest.fixture
def admin_token(db: Database) -> str:
    return create_token(db, "test-admin", "admin")


@pytest.fixture
def worker_token(db: Database) -> str:
    return create_token(db, "test-worker", "worker")


@dataclass
class LiveServer:
    url: str
    settings: Settings
    db: Database


def start_server(settings: Settings, db: Database) -> tuple[LiveServer, object, threading.Thread]:
    import uvicorn

    app = create_app(settings, db)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 10
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.02)
    return LiveServer(f"http://127.0.0.1:{port}", settings, db), server, thread


@pytest.fixture
def live_server(db: Database, settings: Settings) -> Iterator[LiveServer]:
    """A real uvicorn server on a free loopback port, in a thread of this process."""
    live, server, thread = start_server(settings, db)
    yield live
    server.should_exit = True  # type: ignore[attr-defined]
    thread.join(timeout=10)
