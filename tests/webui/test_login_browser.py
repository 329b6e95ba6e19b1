"""Logging in and out with a real Chromium: the login link's code works once and leaves nothing
reusable in the history; ``?token=`` is refused and sets no cookie; the Log out button ends the
session on the server (SQLite and PostgreSQL: the server of ``live_server``)."""

from __future__ import annotations

from typing import Any

import httpx
import pytest

from server.api.deps import COOKIE
from server.stores import auth
from tests.helpers.browser import Server, login_link
from tests.helpers.live_server import LiveServer

pytestmark = pytest.mark.timeout(120)


def _context(browser: Any) -> Any:
    return browser.new_context(viewport={"width": 1280, "height": 860})


def test_the_login_link_works_once_and_the_history_holds_nothing_reusable(
    browser: Any, server: Server
) -> None:
    ctx = _context(browser)
    try:
        pg = ctx.new_page()
        link = login_link(server)
        pg.goto(link)
        assert pg.url == f"{server.url}/"  # redirected, the code gone from the address bar
        pg.locator("#summary").wait_for()
        pg.wait_for_function(
            "() => !document.querySelector('#summary').textContent.includes('Loading')"
        )
        assert pg.locator("#banner").is_hidden()  # logged in: the API answered
        cookies = ctx.cookies()
        (session,) = [c for c in cookies if c["name"] == "impb_token"]
        assert session["httpOnly"] and session["sameSite"] == "Strict"
        assert session["value"] not in link and server.token != session["value"]
    finally:
        ctx.close()
    # The link again (from the history, another browser): refused with a clear page.
    other = _context(browser)
    try:
        pg = other.new_page()
        resp = pg.goto(link)
        assert resp is not None and resp.status == 401
        assert "already used" in pg.locator("#login-problem").inner_text()
        assert not other.cookies()
    finally:
        other.close()


def test_a_token_in_the_address_is_refused_and_sets_no_cookie(browser: Any, server: Server) -> None:
    ctx = _context(browser)
    try:
        pg = ctx.new_page()
        for token in ("garbage", server.token):
            resp = pg.goto(f"{server.url}/runs?status=failed&token={token}")
            assert resp is not None and resp.status == 400
            problem = pg.locator("#login-problem").inner_text()
            assert "does not accept" in problem and "impb token login" in problem
            assert "--server URL" in problem
            assert not ctx.cookies()
        pg.goto(f"{server.url}/runs")  # not logged in by it: the API refuses this browser
        banner = pg.locator("#banner")
        banner.wait_for(state="visible")
        assert "Not logged in" in banner.inner_text()
    finally:
        ctx.close()


# Records every Content-Security-Policy violation of a page (``tests/webui/test_csp.py``).
WATCH_CSP = """
window.__csp = [];
document.addEventListener('securitypolicyviolation', (e) => {
  window.__csp.push(e.violatedDirective + ' ' + e.blockedURI);
});
"""


def test_the_log_out_button_revokes_the_session_and_says_how_to_log_in_again(
    browser: Any, live_server: LiveServer
) -> None:
    """On SQLite and PostgreSQL: every page has the button; clicking it ends the session
    server-side (the old cookie, replayed, gets 401 "revoked") and lands on the logged-out page,
    under the CSP (no inline script)."""
    url = live_server.url
    ctx = _context(browser)
    try:
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda exc: errors.append(str(exc)))
        pg.add_init_script(WATCH_CSP)
        code = auth.create_login_code(live_server.db, live_server.settings.login_code_seconds)
        pg.goto(f"{url}/login?code={code}")
        assert pg.url == f"{url}/"
        (cookie,) = [c for c in ctx.cookies() if c["name"] == COOKIE]
        session = cookie["value"]
        for path in ("/runs", "/launch", "/docs", "/no/such/page", "/"):
            pg.goto(url + path)
            assert pg.get_by_role("button", name="Log out").is_visible(), path
        pg.locator("#summary").wait_for()
        pg.get_by_role("button", name="Log out").click()
        pg.wait_for_url(f"{url}/logged-out")
        assert pg.locator("h1").inner_text() == "You are logged out"
        assert "impb token login" in pg.locator("main").inner_text()
        assert pg.locator("#logout").count() == 0
        assert not [c for c in ctx.cookies() if c["name"] == COOKIE]
        assert pg.evaluate("window.__csp") == [] and errors == []
        with httpx.Client(base_url=url, timeout=30) as copy:  # the old cookie, replayed
            refused = copy.get("/api/runs", headers={"Cookie": f"{COOKIE}={session}"})
            assert refused.status_code == 401
            assert "'dashboard login' was revoked" in refused.json()["detail"]
        pg.goto(f"{url}/runs")
        banner = pg.locator("#banner")
        banner.wait_for(state="visible")
        assert "Not logged in" in banner.inner_text()
    finally:
        ctx.close()
