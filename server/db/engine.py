"""The engine factory: SQLite tuned for a small concurrent service, or PostgreSQL.

SQLite gets WAL (readers never wait for the writer), a busy timeout (a writer waits for another
instead of failing) and foreign keys. Its driver's implicit transactions are replaced by explicit
``BEGIN``s so a writing transaction can take the write lock up front (``BEGIN IMMEDIATE``): a
deferred transaction that reads and then writes can fail at once with "database is locked" when
another writer got in between, without waiting for the busy timeout.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, Engine, create_engine, event
from sqlalchemy.engine import make_url

SQLITE_BUSY_SECONDS = 30.0
WRITE = {"sqlite_begin": "IMMEDIATE"}


def make_engine(url: str, **kwargs: Any) -> Engine:
    """An engine for ``url``; for a SQLite file its directory is created."""
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        if parsed.database and parsed.database != ":memory:":
            create_private(Path(parsed.database))
        engine = create_engine(
            url,
            connect_args={"timeout": SQLITE_BUSY_SECONDS, "check_same_thread": False},
            **kwargs,
        )
        _tune_sqlite(engine)
        return engine
    kwargs.setdefault("pool_pre_ping", True)
    kwargs.setdefault("pool_size", 10)
    kwargs.setdefault("max_overflow", 20)
    return create_engine(url, **kwargs)


def create_private(path: Path) -> None:
    """Make the database's directory (0700) and empty file (0600) if they do not exist yet.

    The database holds every token's hash and every run; SQLite would create the file with the
    umask's mode (typically 0644, world-readable). Its ``-wal`` and ``-shm`` files take the
    database file's mode (SQLite copies it), so they are private too. Existing files keep the
    mode their owner gave them.
    """
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        return
    os.close(fd)


def _lower(text: Any) -> Any:
    return text.lower() if isinstance(text, str) else text


def _tune_sqlite(engine: Engine) -> None:
    @event.listens_for(engine, "connect")
    def _connect(dbapi_connection: Any, _record: Any) -> None:
        dbapi_connection.isolation_level = None  # we emit BEGIN ourselves (see module doc)
        cur = dbapi_connection.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute(f"PRAGMA busy_timeout={int(SQLITE_BUSY_SECONDS * 1000)}")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA synchronous=NORMAL")  # safe with WAL; a crash loses no committed data
        cur.close()
        # Python's lower-casing for case-insensitive search (SQLite's ``lower`` folds ASCII
        # only, so "LÄRM" would not find "Lärm"): server.stores.run_query.fold.
        dbapi_connection.create_function("impb_lower", 1, _lower, deterministic=True)

    @event.listens_for(engine, "begin")
    def _begin(conn: Any) -> None:
        mode = conn.get_execution_options().get("sqlite_begin", "DEFERRED")
        conn.exec_driver_sql(f"BEGIN {mode}")


@contextmanager
def sqlite_foreign_keys_off(conn: Connection) -> Iterator[None]:
    """Schema changes on ``conn`` with SQLite's foreign-key enforcement off; on again after.

    A migration that rebuilds a table (SQLite's "12 steps" of
    https://www.sqlite.org/lang_altertable.html: create the new table, copy the rows, drop the
    old one, rename the new one) drops a table other rows refer to; with enforcement on, that
    drop deletes every row whose ``ON DELETE CASCADE`` points into it. SQLite ignores the pragma
    inside a transaction, so it is set on the driver's connection before the migrations begin
    one, and set back once their work is committed (or rolled back): the connection returns to
    the pool as every connection of the app is, with foreign keys on. A connection already in a
    transaction is left as it is (a rebuilding migration then refuses to run). Elsewhere (e.g.
    PostgreSQL, whose DDL keeps the rows) this does nothing.
    """
    if conn.dialect.name != "sqlite" or conn.in_transaction():
        yield
        return
    raw = conn.connection.driver_connection
    assert raw is not None
    raw.execute("PRAGMA foreign_keys=OFF")
    try:
        yield
        if conn.in_transaction():
            conn.commit()
    finally:
        if conn.in_transaction():
            conn.rollback()
        raw.execute("PRAGMA foreign_keys=ON")
