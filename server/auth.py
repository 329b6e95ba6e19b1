"""API tokens: made with ``secrets``, kept as sha256, compared in constant time.

Two scopes: ``admin`` does everything; ``worker`` may read and may claim and report runs, but not
create or cancel them (a compute node's token cannot reshape the queue).
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import os
import secrets
import time
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path

from sqlalchemy import select, update

from server.db.models import Token
from server.db.session import Database, utcnow
from server.errors import InvalidInput, StorageError, Unauthorized

log = logging.getLogger("impb.server")

SCOPES = ("admin", "worker")
PREFIX = "impb_"
TOUCH_EVERY = timedelta(seconds=60)  # last_used_at is refreshed at most this often
CACHE_SECONDS = 10.0  # a checked token is trusted this long without a query


@dataclass(frozen=True)
class Principal:
    """Who is calling: the token's id, name and scope."""

    token_id: int
    name: str
    scope: str

    @property
    def is_admin(self) -> bool:
        return self.scope == "admin"


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def new_token() -> str:
    return PREFIX + secrets.token_urlsafe(24)


def create_token(db: Database, name: str, scope: str = "admin") -> str:
    """Make a token, store its hash, and return the token itself (shown once)."""
    if scope not in SCOPES:
        raise InvalidInput(f"scope: must be one of {', '.join(SCOPES)}, not {scope!r}")
    token = new_token()
    with db.transaction() as s:
        s.add(Token(name=name, scope=scope, hash=hash_token(token), created_at=utcnow()))
    return token


def list_tokens(db: Database) -> list[Token]:
    with db.transaction(write=False) as s:
        return list(s.scalars(select(Token).order_by(Token.id)))


def cached(db: Database, token: str) -> Principal | None:
    """The principal of a token checked less than ``CACHE_SECONDS`` ago (no query), else None."""
    hit = db.cache.get(("token", hash_token(token)))
    if isinstance(hit, tuple) and hit[1] > time.monotonic():
        return hit[0]
    return None


def authenticate(db: Database, token: str | None) -> Principal:
    """The principal of ``token``, or ``Unauthorized``."""
    if not token:
        raise Unauthorized("missing token: send `Authorization: Bearer <token>`")
    hit = cached(db, token)
    if hit is not None:
        return hit
    digest = hash_token(token)
    with db.transaction(write=False) as s:
        row = s.scalars(select(Token).where(Token.hash == digest)).first()
        # The lookup is by hash (an index); the compare below keeps the final check constant-time.
        if row is None or not hmac.compare_digest(row.hash, digest):
            raise Unauthorized("invalid token")
        principal = Principal(row.id, row.name, row.scope)
        stale = row.last_used_at is None or utcnow() - row.last_used_at > TOUCH_EVERY
    db.cache[("token", digest)] = (principal, time.monotonic() + CACHE_SECONDS)
    if stale:
        # Best effort: a request must not fail because its bookkeeping cannot be written (a
        # full disk, a long write lock): reads keep being served; the next call retries.
        try:
            with db.transaction() as s:
                s.execute(
                    update(Token)
                    .where(Token.id == principal.token_id)
                    .values(last_used_at=utcnow())
                )
        except StorageError as exc:
            log.warning("token %s: last use not recorded: %s", principal.name, exc.message)
    return principal


def ensure_first_token(db: Database, token_file: Path) -> str:
    """The data directory's token: made (admin scope) at first start, reused afterwards.

    If the file's token is unknown to the database (a new database), it is registered again.
    """
    if token_file.exists():
        token = token_file.read_text().strip()
        if token:
            digest = hash_token(token)
            with db.transaction() as s:
                if s.scalars(select(Token).where(Token.hash == digest)).first() is None:
                    s.add(Token(name="first", scope="admin", hash=digest, created_at=utcnow()))
            return token
    token = create_token(db, "first", "admin")
    token_file.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(token_file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(token + "\n")
    return token
