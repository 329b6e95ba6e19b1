"""Dashboard login over HTTP, against a real uvicorn on loopback (SQLite, and PostgreSQL when
``$IMPB_TEST_POSTGRES_URL`` is set): the one-time code of a login link, and ``?token=`` on any
page checked before any cookie is set, then stripped by a redirect."""

from __future__ import annotations

import threading
from datetime import timedelta

import httpx
import pytest
from sqlalchemy import update

from server import auth
from server.api.deps import COOKIE
from server.db.models import LoginCode, Token
from server.db.session import utcnow
from tests.helpers.live_server import LiveServer

PAGES = ["/", "/runs", "/launch", "/experiments/1", "/runs/1"]


def browser(live: LiveServer) -> httpx.Client:
    return httpx.Client(base_url=live.url, timeout=30, follow_redirects=False)


@pytest.mark.parametrize("bad", ["garbage", "impb_not-a-token", ""])
def test_a_wrong_token_in_the_address_sets_no_cookie_and_says_it_is_wrong(
    live_server: LiveServer, bad: str
) -> None:
    with browser(live_server) as b:
        for path in PAGES:
            r = b.get(path, params={"token": bad, "status": "failed"})
            assert r.status_code == 401, (path, r.status_code)
            assert "set-cookie" not in r.headers, path
            assert COOKIE not in b.cookies
            assert "The token in this address is wrong" in r.text
            assert "Not logged in" not in r.text
            assert r.headers["cache-control"] == "no-store"
        assert b.get("/api/runs").status_code == 401  # still not logged in


def test_a_valid_token_sets_the_cookie_and_is_dropped_from_the_address(
    live_server: LiveServer, admin_token: str
) -> None:
    with browser(live_server) as b:
        r = b.get("/runs", params=[("status", "failed"), ("token", admin_token), ("x", "a b")])
        assert r.status_code == 303
        assert r.headers["location"] == "/runs?status=failed&x=a+b"  # others kept, in order
        assert admin_token not in r.headers["location"]
        cookie = r.headers["set-cookie"]
        assert "HttpOnly" in cookie and "samesite=strict" in cookie.lower() and "Path=/" in cookie
        assert b.get("/api/runs").status_code == 200  # the cookie authenticates
        for path in PAGES:
            r = b.get(path, params={"token": admin_token})
            assert r.status_code == 303 and r.headers["location"] == path


def test_a_revoked_or_expired_token_in_the_address_is_refused_with_the_reason(
    live_server: LiveServer, db
) -> None:
    revoked, row = auth.issue_token(db, "gone", "admin")
    auth.revoke_token(db, row.id)
    expired, row2 = auth.issue_token(db, "old", "admin", expires_in=3600)
    with db.transaction() as s:
        s.execute(
            update(Token).where(Token.id == row2.id).values(expires_at=utcnow() - timedelta(1))
        )
    with browser(live_server) as b:
        r = b.get("/", params={"token": revoked})
        assert r.status_code == 401 and "was revoked" in r.text and "set-cookie" not in r.headers
        r = b.get("/", params={"token": expired})
        assert r.status_code == 401 and "expired at" in r.text and "set-cookie" not in r.headers


def test_a_login_from_another_site_is_refused_before_anything_is_checked_or_spent(
    live_server: LiveServer, admin_token: str, db
) -> None:
    code = auth.create_login_code(db, 600)
    cross = {"Sec-Fetch-Site": "cross-site"}
    with browser(live_server) as b:
        r = b.get("/", params={"token": admin_token}, headers=cross)
        assert r.status_code == 403 and "set-cookie" not in r.headers
        assert "opened from another site" in r.text
        r = b.get("/login", params={"code": code}, headers=cross)
        assert r.status_code == 403 and "set-cookie" not in r.headers
        # Pasted into the address bar (Sec-Fetch-Site: none), the same code still works.
        r = b.get("/login", params={"code": code}, headers={"Sec-Fetch-Site": "none"})
        assert r.status_code == 303


def test_a_login_code_works_once_for_a_session_token_never_in_the_address(
    live_server: LiveServer, db
) -> None:
    code = auth.create_login_code(db, live_server.settings.login_code_seconds)
    assert code.startswith(auth.CODE_PREFIX)
    with browser(live_server) as b:
        r = b.get("/login", params={"code": code})
        assert r.status_code == 303 and r.headers["location"] == "/"
        assert "HttpOnly" in r.headers["set-cookie"]
        session = b.cookies[COOKIE]
        assert session != code and code not in r.headers["location"]
        assert b.get("/api/runs").status_code == 200
        who = auth.authenticate(db, session)
        assert who.name == auth.SESSION_NAME and who.is_admin
        assert who.expires_at is not None  # the session ends (login_session_seconds)
        assert "Max-Age=" in r.headers["set-cookie"]
    with browser(live_server) as again:  # the address from the history, used again
        r = again.get("/login", params={"code": code})
        assert r.status_code == 401 and "set-cookie" not in r.headers
        assert "already used" in r.text and "works once" in r.text
    with pytest.raises(auth.Unauthorized, match="login code is not a token"):
        auth.authenticate(db, code)  # nor is the code a bearer token


def test_an_expired_or_unknown_login_code_is_refused_with_the_reason(
    live_server: LiveServer, db
) -> None:
    code = auth.create_login_code(db, 600)
    with db.transaction() as s:
        s.execute(update(LoginCode).values(expires_at=utcnow() - timedelta(seconds=1)))
    with browser(live_server) as b:
        r = b.get("/login", params={"code": code})
        assert r.status_code == 401 and "expired at" in r.text and "set-cookie" not in r.headers
        r = b.get("/login", params={"code": "impbl_made-up"})
        assert r.status_code == 401 and "unknown" in r.text
        r = b.get("/login")
        assert r.status_code == 401 and "no login code" in r.text


def test_a_login_code_spent_by_many_at_once_opens_one_session(live_server: LiveServer, db) -> None:
    code = auth.create_login_code(db, 600)
    statuses: list[int] = []
    start = threading.Barrier(6)

    def use() -> None:
        with browser(live_server) as b:
            start.wait()
            statuses.append(b.get("/login", params={"code": code}).status_code)

    threads = [threading.Thread(target=use) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(statuses) == [303] + [401] * 5
    sessions = [t for t in auth.list_tokens(db) if t.name == auth.SESSION_NAME]
    assert len(sessions) == 1
