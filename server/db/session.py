"""The transaction scope: one ``with`` block commits, or rolls back and raises the service's error.

Like Optuna's ``_create_scoped_session``: routes and the queue never see a driver exception; an
integrity error becomes ``Conflict`` and a locked or lost database becomes ``StorageError``.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import Any, TypeVar, cast

from sqlalchemy import Engine
from sqlalchemy.exc import DBAPIError, IntegrityError, OperationalError, SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from server.db.cache import BoundedCache, CacheUse
from server.db.engine import WRITE
from server.errors import Conflict, StorageError, StorageFull


def utcnow() -> datetime:
    """Naive UTC: what every timestamp column holds (SQLite keeps no time zone)."""
    return datetime.now(UTC).replace(tzinfo=None)


K = TypeVar("K")
V = TypeVar("V")


class Database:
    """An engine and two session makers: reads (deferred) and writes (SQLite: BEGIN IMMEDIATE)."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self._read = sessionmaker(engine, expire_on_commit=False)
        self._write = sessionmaker(engine.execution_options(**WRITE), expire_on_commit=False)
        self._caches: dict[CacheUse[Any, Any], BoundedCache[Any, Any]] = {}
        self._caches_lock = threading.Lock()

    def cache_of(self, use: CacheUse[K, V]) -> BoundedCache[K, V]:
        """This database's cache for ``use`` (made on first use): one per use, so no use's
        entries are evicted or cleared by another's."""
        with self._caches_lock:
            cache = self._caches.get(use)
            if cache is None:
                cache = self._caches[use] = BoundedCache(use)
            return cast(BoundedCache[K, V], cache)

    @contextmanager
    def transaction(self, write: bool = True) -> Iterator[Session]:
        """A session in one transaction: committed at the end, rolled back on any error."""
        session = (self._write if write else self._read)()
        try:
            yield session
            session.commit()
        except IntegrityError as exc:
            session.rollback()
            raise Conflict(f"conflicting change: {_short(exc)}") from exc
        except (OperationalError, DBAPIError) as exc:
            session.rollback()
            if _disk_full(exc):
                raise StorageFull(
                    f"the server's disk is full, nothing was written: {_short(exc)}; "
                    "free space under the data directory (reads still work)"
                ) from exc
            raise StorageError(f"database unavailable: {_short(exc)}") from exc
        except SQLAlchemyError as exc:
            session.rollback()
            raise StorageError(f"database error: {_short(exc)}") from exc
        except BaseException:
            session.rollback()
            raise
        finally:
            session.close()

    def dispose(self) -> None:
        self.engine.dispose()


def _disk_full(exc: DBAPIError) -> bool:
    """SQLite's SQLITE_FULL (a full disk or tmpfs) or PostgreSQL's disk_full (SQLSTATE 53100)."""
    orig = getattr(exc, "orig", None)
    name = getattr(orig, "sqlite_errorname", "")
    sqlstate = getattr(orig, "sqlstate", None) or getattr(orig, "pgcode", None)
    return name == "SQLITE_FULL" or sqlstate == "53100" or "disk is full" in str(orig)


def _short(exc: SQLAlchemyError) -> str:
    orig = getattr(exc, "orig", None)
    return str(orig if orig is not None else exc).splitlines()[0][:300]
