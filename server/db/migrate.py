"""Schema migrations: upgrade under a lock, and refuse a database whose schema is not the code's.

The Alembic scripts ship inside the installed package (``migrations/``), so ``impb db upgrade``
works from a wheel. Two servers starting together take a lock first (an advisory lock on
PostgreSQL, a file lock next to a SQLite file), so the schema is upgraded once.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from importlib.resources import files
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Connection, Engine, text
from sqlalchemy.engine import make_url

from server.errors import SchemaOutOfDate

PG_LOCK_KEY = 0x1_3B_2024  # any constant shared by every impb server
UPGRADE_HINT = "impb db upgrade"


def alembic_config(url: str | None = None) -> Config:
    root = Path(str(files("migrations")))
    cfg = Config(str(root / "alembic.ini"))
    cfg.set_main_option("script_location", str(root))
    if url:
        cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return cfg


def head_revision() -> str:
    head = ScriptDirectory.from_config(alembic_config()).get_current_head()
    assert head is not None
    return head


def current_revision(conn: Connection) -> str | None:
    return MigrationContext.configure(conn).get_current_revision()


def upgrade(engine: Engine, revision: str = "head") -> None:
    """Upgrade the schema to ``revision``, once even if several processes try at the same time."""
    with _lock(engine), engine.connect() as conn:
        cfg = alembic_config()
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, revision)
        conn.commit()


def check(engine: Engine) -> None:
    """Raise ``SchemaOutOfDate`` (naming the fix) unless the schema is at the code's head."""
    with engine.connect() as conn:
        current = current_revision(conn)
    head = head_revision()
    if current != head:
        where = "empty" if current is None else f"at revision {current}"
        raise SchemaOutOfDate(
            f"the database schema is {where}, this version of impb needs {head}: "
            f"run `{UPGRADE_HINT}` (with the same --data-dir or IMPB_DATABASE_URL)"
        )


@contextmanager
def _lock(engine: Engine) -> Iterator[None]:
    url = make_url(str(engine.url))
    if url.get_backend_name() == "postgresql":
        with engine.connect() as conn:
            conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": PG_LOCK_KEY})
            conn.commit()
            try:
                yield
            finally:
                conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": PG_LOCK_KEY})
                conn.commit()
        return
    if url.get_backend_name() == "sqlite" and url.database and url.database != ":memory:":
        lock_path = Path(url.database).with_suffix(".migrate.lock")
        lock_path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        fd = os.open(lock_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
        with os.fdopen(fd, "a") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)
        return
    yield
