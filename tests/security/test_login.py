"""Dashboard login and logout over HTTP, against a real uvicorn on loopback (SQLite, and
PostgreSQL when ``$IMPB_TEST_POSTGRES_URL`` is set): the one-time code of a login link (made in
the database or by ``POST /api/login-codes``), ``?token=`` refused on every page, and the logout
that revokes the session."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import timedelta

import httpx
import pytest
from sqlalchemy import select, update

from server.api.deps import COOKIE
from server.db.models import LoginCode, Token
from server.db.session import utcnow
from server.stores import auth
from tests.helpers.live_server import LiveServer

PAGES = ["/", "/runs", "/launch", "/experiments/1", "/runs/1"]


def browser(live: LiveServer) -> httpx.Client:
    return httpx.Client(base_url=live.url, timeout=30, follow_redirects=False)


def test_an_api_token_in_the_address_is_refused_with_a_page_saying_how_to_log_in(
    live_server: LiveServer, admin_token: str, worker_token: str
) -> None:
    """Whatever the token (valid admin or worker, wrong, empty), the page refuses it unlooked-at:
    no cookie, no session, and the way to log in (``impb token login``, ``--server``)."""
    with browser(live_server) as b:
        for token in (admin_token, worker_token, "garbage", ""):
            for path in [*PAGES, "/login"]:
                r = b.get(path, params={"status": "failed", "token": token})
                assert r.status_code == 400, (path, r.status_code)
                assert "set-cookie" not in r.headers, path
                assert "Tokens are not accepted in an address" in r.text
                assert "impb token login" in r.text and "--server URL" in r.text
                assert r.headers["cache-control"] == "no-store"
                assert r.headers["referrer-policy"] == "no-referrer"
        assert COOKIE not in b.cookies
        assert b.get("/api/runs").status_code == 401  # not a session: still logged out
    with live_server.db.transaction(write=False) as s:
        used = s.scalars(select(Token.last_used_at).where(Token.name == "test-admin")).one()
    assert used is None  # the valid admin token was not even looked up
    # A login link's one-time code keeps working.
    with browser(live_server) as b:
        code = auth.create_login_code(live_server.db, 600)
        r = b.get("/login", params={"code": code})
        assert r.status_code == 303 and b.get("/api/runs").status_code == 200


def test_a_login_from_another_site_is_refused_before_anything_is_checked_or_spent(
    live_server: LiveServer, db
) -> None:
    code = auth.create_login_code(db, 600)
    cross = {"Sec-Fetch-Site": "cross-site"}
    with browser(live_server) as b:
        r = b.get("/login", params={"code": code}, headers=cross)
        assert "opened from another site" in r.text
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


@contextmanager
def _logged_in(live: LiveServer) -> Iterator[httpx.Client]:
    with browser(live) as b:
        r = b.get("/login", params={"code": auth.create_login_code(live.db, 600)})
        assert r.status_code == 303
        yield b


CSRF = {"X-Requested-With": "impb"}


def test_logout_revokes_the_session_so_a_copied_cookie_stops_working_too(
    live_server: LiveServer, db
) -> None:
    with _logged_in(live_server) as b:
        session = b.cookies[COOKIE]
        who = auth.authenticate(db, session)
        with browser(live_server) as copy:  # the same cookie, copied to another client
            copy.cookies.set(COOKIE, session)
            assert copy.get("/api/runs").status_code == 200
            r = b.post("/logout", headers=CSRF)
            assert r.status_code == 200, r.text
            assert r.json() == {"revoked": who.token_id, "kept": None}
            assert r.headers["cache-control"] == "no-store"
            cleared = r.headers["set-cookie"]
            assert cleared.startswith(f"{COOKIE}=") and "Max-Age=0" in cleared
            assert "Path=/" in cleared and "HttpOnly" in cleared
            assert COOKIE not in b.cookies
            assert b.get("/api/runs").status_code == 401
            refused = copy.get("/api/runs")
            assert refused.status_code == 401 and "was revoked" in refused.json()["detail"]
        page = b.get("/logged-out")
        assert page.status_code == 200 and "You are logged out" in page.text
        assert "impb token login" in page.text and 'id="logout"' not in page.text
    (row,) = [t for t in auth.list_tokens(db) if t.id == who.token_id]
    assert auth.token_state(row) == "revoked"
    # Logged out already (or never logged in, or a cookie the server refuses): nothing to
    # revoke, the cookie is cleared all the same.
    with browser(live_server) as b:
        b.cookies.set(COOKIE, "impb_not-a-token")
        r = b.post("/logout", headers=CSRF)
        assert r.status_code == 200 and r.json() == {"revoked": None, "kept": None}
        assert (
            r.headers["set-cookie"].startswith(f"{COOKIE}=")
            and "Max-Age=0" in r.headers["set-cookie"]
        )


def test_logout_needs_the_csrf_header_and_a_cross_site_one_is_refused(
    live_server: LiveServer, db
) -> None:
    with _logged_in(live_server) as b:
        session = b.cookies[COOKIE]
        for headers in (
            {},
            {"X-Requested-With": "XMLHttpRequest"},
            {**CSRF, "Sec-Fetch-Site": "cross-site"},
        ):
            r = b.post("/logout", headers=headers)
            assert r.status_code == 403, (headers, r.status_code)
            assert "set-cookie" not in r.headers and r.json()["code"] == "forbidden"
        form = b.post("/logout", data={"x": "1"})  # what a cross-site form can send
        assert form.status_code == 403
        assert b.cookies[COOKIE] == session
        assert b.get("/api/runs").status_code == 200  # still logged in
        assert auth.authenticate(db, session).is_session
        # A GET (a link, an <img>) does not log out.
        assert b.get("/logout").status_code in (404, 405)
        assert b.get("/api/runs").status_code == 200


def test_logout_clears_an_api_token_cookie_without_revoking_the_token(
    live_server: LiveServer, admin_token: str, db
) -> None:
    """A cookie holding an API token (not a session: set by hand, or by an older version's
    ``?token=``) is dropped from the browser; the token, which other clients may hold, stays."""
    who = auth.authenticate(db, admin_token)
    with browser(live_server) as b:
        b.cookies.set(COOKIE, admin_token)
        r = b.post("/logout", headers=CSRF)
        assert r.status_code == 200 and r.json() == {"revoked": None, "kept": who.token_id}
        assert (
            r.headers["set-cookie"].startswith(f"{COOKIE}=")
            and "Max-Age=0" in r.headers["set-cookie"]
        )
        page = b.get("/logged-out", params={"kept": who.token_id})
        assert f"impb token revoke {who.token_id}" in page.text
        assert "<script>" not in b.get("/logged-out", params={"kept": "<script>"}).text
    db.cache_of(auth.TOKENS).clear()
    assert auth.authenticate(db, admin_token).token_id == who.token_id


def test_login_codes_over_http_are_for_admin_tokens_only(
    live_server: LiveServer, admin_token: str, worker_token: str, db
) -> None:
    def post(headers: dict[str, str]) -> httpx.Response:
        with browser(live_server) as c:
            return c.post("/api/login-codes", headers=headers)

    assert post({}).status_code == 401
    assert post({"Authorization": "Bearer impb_not-a-token"}).status_code == 401
    refused = post({"Authorization": f"Bearer {worker_token}"})
    assert refused.status_code == 403 and "needs admin" in refused.json()["detail"]
    r = post({"Authorization": f"Bearer {admin_token}"})
    assert r.status_code == 201, r.text
    made = r.json()
    assert set(made) == {"code", "url", "expires_at", "expires_in_seconds"}
    assert made["code"].startswith(auth.CODE_PREFIX)
    assert made["url"] == f"{live_server.url}/login?code={made['code']}"
    lifetime = live_server.settings.login_code_seconds
    assert made["expires_in_seconds"] == lifetime
    with db.transaction(write=False) as s:
        row = s.scalars(
            select(LoginCode).where(LoginCode.hash == auth.hash_token(made["code"]))
        ).one()
        assert row.scope == "admin" and row.used_at is None
        assert row.expires_at - row.created_at == timedelta(seconds=lifetime)
    with browser(live_server) as b:  # the link works, once
        assert b.get(made["url"]).status_code == 303
        assert b.get("/api/runs").status_code == 200
        # A dashboard session is an admin: it may make a code, with the CSRF header.
        assert b.post("/api/login-codes").status_code == 403
        assert b.post("/api/login-codes", headers=CSRF).status_code == 201
    with browser(live_server) as again:
        assert again.get(made["url"]).status_code == 401
