"""Logging in with a real Chromium: the login link's code works once and leaves nothing
reusable in the history; ``?token=`` is checked, then dropped from the address; a wrong token
says so (not "Not logged in") and sets no cookie."""

from __future__ import annotations

from typing import Any

import pytest

from tests.helpers.browser import Server, login_link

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


def test_a_token_in_the_address_is_checked_then_dropped(browser: Any, server: Server) -> None:
    ctx = _context(browser)
    try:
        pg = ctx.new_page()
        resp = pg.goto(f"{server.url}/runs?status=failed&token=garbage")
        assert resp is not None and resp.status == 401
        assert "The token in this address is wrong" in pg.locator("#login-problem").inner_text()
        assert "Not logged in" not in pg.content()
        assert not ctx.cookies()
        pg.goto(f"{server.url}/runs?status=failed&token={server.token}")
        assert pg.url == f"{server.url}/runs?status=failed"
        assert [c["name"] for c in ctx.cookies()] == ["impb_token"]
        pg.wait_for_function(
            "() => !document.querySelector('#summary').textContent.includes('Loading')"
        )
        assert pg.locator("#banner").is_hidden()
    finally:
        ctx.close()
