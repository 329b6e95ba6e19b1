"""API tokens: made with ``secrets``, kept as sha256, compared in constant time.

Two scopes: ``admin`` does everything; ``worker`` may read and may claim and report runs, but not
create or cancel them (a compute node's token cannot reshape the queue).

A token may expire (``expires_at``) and may be revoked (``revoked_at``); ``authenticate`` refuses
both with a 401 that says which. A checked token is trusted from a per-process cache for at most
``CACHE_SECONDS`` (counted from before its query), so a revocation made by any server process on
the same database is seen by every other within that time: one indexed query per token and
second is what the guarantee costs (``bench/bench_auth.py`` measures it).

The dashboard's login link carries a one-time code (``login_codes``), not a token: exchanged once,
before it expires, for a session token whose value only ever lives in the HttpOnly cookie, so the
browser's history holds nothing reusable. Logging out revokes that session token (``end_session``),
so a copy of the cookie stops working too; an API token is never revoked by a logout, since other
clients may hold it.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import os
import secrets
import time
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any, cast

from sqlalchemy import CursorResult, delete, select, update

from server.db.cache import CacheUse
from server.db.models import LoginCode, Token
from server.db.session import Database, utcnow
from server.errors import InvalidInput, NotFound, StorageError, Unauthorized

log = logging.getLogger("impb.server")

SCOPES = ("admin", "worker")
PREFIX = "impb_"
CODE_PREFIX = "impbl_"  # a login code: never accepted as a token
TOUCH_EVERY = timedelta(seconds=60)  # last_used_at is refreshed at most this often
CACHE_SECONDS = 1.0  # a checked token is trusted this long without a query (revocation bound)
MAX_LIFETIME_SECONDS = 10 * 366 * 24 * 3600  # the longest expiry a token may be given
SESSION_NAME = "dashboard login"
CODES_KEPT = timedelta(days=1)  # a spent or expired login code is remembered this long


@dataclass(frozen=True)
class Principal:
    """Who is calling: the token's id, name and scope (and when it expires, if it does)."""

    token_id: int
    name: str
    scope: str
    expires_at: datetime | None = None

    @property
    def is_admin(self) -> bool:
        return self.scope == "admin"

    @property
    def is_session(self) -> bool:
        """A dashboard session (minted by ``exchange_login_code``), not an API token."""
        return self.name == SESSION_NAME


# Checked tokens by their sha256, each trusted until its deadline (``CACHE_SECONDS`` after its
# check, never past its expiry); a revocation in this process drops its entries at once.
TOKENS: CacheUse[str, Principal] = CacheUse("tokens", max_size=10_000)


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def new_token() -> str:
    return PREFIX + secrets.token_urlsafe(24)


def _check_scope(scope: str) -> None:
    if scope not in SCOPES:
        raise InvalidInput(f"scope: must be one of {', '.join(SCOPES)}, not {scope!r}")


def _expiry(expires_in: float | None) -> datetime | None:
    if expires_in is None:
        return None
    if not 0 < expires_in <= MAX_LIFETIME_SECONDS:
        raise InvalidInput(
            f"expires_in: must be more than 0 and at most {MAX_LIFETIME_SECONDS} seconds "
            f"(10 years), not {expires_in!r}"
        )
    return utcnow() + timedelta(seconds=expires_in)


def issue_token(
    db: Database, name: str, scope: str = "admin", expires_in: float | None = None
) -> tuple[str, Token]:
    """Make a token (expiring ``expires_in`` seconds from now, or never), store its hash, and
    return the token itself (shown once) with its row."""
    _check_scope(scope)
    expires_at = _expiry(expires_in)
    token = new_token()
    row = Token(
        name=name, scope=scope, hash=hash_token(token), created_at=utcnow(), expires_at=expires_at
    )
    with db.transaction() as s:
        s.add(row)
    return token, row


def create_token(
    db: Database, name: str, scope: str = "admin", expires_in: float | None = None
) -> str:
    """Make a token, store its hash, and return the token itself (shown once)."""
    return issue_token(db, name, scope, expires_in)[0]


def list_tokens(db: Database) -> list[Token]:
    with db.transaction(write=False) as s:
        return list(s.scalars(select(Token).order_by(Token.id)))


def find_tokens(db: Database, name_or_id: str) -> list[Token]:
    """The token whose id is ``name_or_id``, else every token of that name."""
    with db.transaction(write=False) as s:
        if name_or_id.isdigit():
            row = s.get(Token, int(name_or_id))
            if row is not None:
                return [row]
        return list(s.scalars(select(Token).where(Token.name == name_or_id).order_by(Token.id)))


def revoke_token(db: Database, token_id: int) -> Token:
    """Revoke a token (again is a no-op). Every server process refuses it within
    ``CACHE_SECONDS``; this one at once."""
    with db.transaction() as s:
        s.execute(
            update(Token)
            .where(Token.id == token_id, Token.revoked_at.is_(None))
            .values(revoked_at=utcnow())
            .execution_options(synchronize_session=False)
        )
        row = s.get(Token, token_id, populate_existing=True)
        if row is None:
            raise NotFound(f"token {token_id} not found")
    db.cache_of(TOKENS).drop(lambda _digest, principal: principal.token_id == token_id)
    return row


def token_state(row: Token, now: datetime | None = None) -> str:
    """``active``, ``expired`` or ``revoked``: what ``impb token list`` and the API show."""
    now = now or utcnow()
    if row.revoked_at is not None:
        return "revoked"
    if row.expires_at is not None and row.expires_at <= now:
        return "expired"
    return "active"


def _when(t: datetime) -> str:
    return f"{t:%Y-%m-%d %H:%M:%S} UTC"


def cached(db: Database, token: str) -> Principal | None:
    """The principal of a token checked less than ``CACHE_SECONDS`` ago (no query), else None."""
    return db.cache_of(TOKENS).get(hash_token(token))


def authenticate(db: Database, token: str | None) -> Principal:
    """The principal of ``token``, or ``Unauthorized`` (unknown, revoked or expired)."""
    if not token:
        raise Unauthorized("missing token: send `Authorization: Bearer <token>`")
    hit = cached(db, token)
    if hit is not None:
        return hit
    digest = hash_token(token)
    # Both clocks read before the query: a revocation it misses is seen a second later, and the
    # cache's deadline never passes the token's expiry.
    checked, now = time.monotonic(), utcnow()
    with db.transaction(write=False) as s:
        row = s.scalars(select(Token).where(Token.hash == digest)).first()
        # The lookup is by hash (an index); the compare below keeps the final check constant-time.
        if row is None or not hmac.compare_digest(row.hash, digest):
            if token.startswith(CODE_PREFIX):
                raise Unauthorized("a login code is not a token: open it as a login link")
            raise Unauthorized("invalid token")
        if row.revoked_at is not None:
            raise Unauthorized(f"token {row.name!r} was revoked at {_when(row.revoked_at)}")
        if row.expires_at is not None and row.expires_at <= now:
            raise Unauthorized(
                f"token {row.name!r} expired at {_when(row.expires_at)}: make a new one"
            )
        principal = Principal(row.id, row.name, row.scope, row.expires_at)
        stale = row.last_used_at is None or now - row.last_used_at > TOUCH_EVERY
    until = checked + CACHE_SECONDS
    if principal.expires_at is not None:
        until = min(until, checked + (principal.expires_at - now).total_seconds())
    db.cache_of(TOKENS).put(digest, principal, until)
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


# -- login codes -------------------------------------------------------------------------------
def issue_login_code(db: Database, seconds: float, scope: str = "admin") -> tuple[str, datetime]:
    """A one-time login code, exchangeable for ``seconds`` (``Settings.login_code_seconds``),
    with the moment it expires."""
    _check_scope(scope)
    code = CODE_PREFIX + secrets.token_urlsafe(24)
    now = utcnow()
    expires_at = now + timedelta(seconds=seconds)
    with db.transaction() as s:
        # Codes a day past their expiry go (until then a reused one is refused by name).
        s.execute(delete(LoginCode).where(LoginCode.expires_at < now - CODES_KEPT))
        s.add(LoginCode(hash=hash_token(code), scope=scope, created_at=now, expires_at=expires_at))
    return code, expires_at


def create_login_code(db: Database, seconds: float, scope: str = "admin") -> str:
    """A one-time login code, exchangeable for ``seconds`` (``Settings.login_code_seconds``)."""
    return issue_login_code(db, seconds, scope)[0]


def exchange_login_code(db: Database, code: str, session_seconds: float) -> tuple[str, Principal]:
    """Spend ``code`` (once: the update that marks it used is the check) for a new session token
    expiring in ``session_seconds``; ``Unauthorized`` saying why when it cannot be."""
    digest = hash_token(code)
    now = utcnow()
    with db.transaction() as s:
        spent = cast(
            CursorResult[Any],
            s.execute(
                update(LoginCode)
                .where(
                    LoginCode.hash == digest,
                    LoginCode.used_at.is_(None),
                    LoginCode.expires_at > now,
                )
                .values(used_at=now)
                .execution_options(synchronize_session=False)
            ),
        ).rowcount
        if spent != 1:
            row = s.scalars(select(LoginCode).where(LoginCode.hash == digest)).first()
            if row is None:
                raise Unauthorized("this login code is unknown")
            if row.used_at is not None:
                raise Unauthorized(
                    f"this login link was already used (at {_when(row.used_at)}); "
                    "a login link works once"
                )
            raise Unauthorized(f"this login link expired at {_when(row.expires_at)}")
        row = s.scalars(select(LoginCode).where(LoginCode.hash == digest)).one()
        token = new_token()
        session = Token(
            name=SESSION_NAME,
            scope=row.scope,
            hash=hash_token(token),
            created_at=now,
            expires_at=now + timedelta(seconds=session_seconds),
        )
        s.add(session)
        s.flush()
        principal = Principal(session.id, session.name, session.scope, session.expires_at)
    return token, principal


@dataclass(frozen=True)
class SessionEnd:
    """What a logout did: the session token it revoked, or the API token it left alone."""

    revoked: Principal | None = None
    kept: Principal | None = None


def end_session(db: Database, token: str | None) -> SessionEnd:
    """Log out the dashboard cookie's ``token``: a session token is revoked (every server
    process refuses it within ``CACHE_SECONDS``, this one at once); a valid API token is kept,
    since other clients may hold it; a missing or already refused token leaves nothing to do."""
    if not token:
        return SessionEnd()
    try:
        principal = authenticate(db, token)
    except Unauthorized:
        return SessionEnd()
    if not principal.is_session:
        return SessionEnd(kept=principal)
    revoke_token(db, principal.token_id)
    return SessionEnd(revoked=principal)


def ensure_first_token(db: Database, token_file: Path) -> str:
    """The data directory's token: made (admin scope) at first start, reused afterwards.

    If the file's token is unknown to the database (a new database), it is registered again; if
    it was revoked or has expired, a new one replaces it (revoking it rotates it at next start).
    """
    if token_file.exists():
        token = token_file.read_text().strip()
        if token:
            digest = hash_token(token)
            with db.transaction() as s:
                row = s.scalars(select(Token).where(Token.hash == digest)).first()
                if row is None:
                    s.add(Token(name="first", scope="admin", hash=digest, created_at=utcnow()))
                    return token
                if token_state(row) == "active":
                    return token
            log.warning("the token in %s is %s: making a new one", token_file, token_state(row))
    token = create_token(db, "first", "admin")
    token_file.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(token_file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(token + "\n")
    return token
