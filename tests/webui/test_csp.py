"""The dashboard and the API documentation work under the Content-Security-Policy
(``server.headers``): in headless Chromium, no page reports a CSP violation, and the dashboard's
scripts still draw (its own tests in ``test_browser.py`` run under the same policy).

Playwright's ``wait_for_function`` evaluates a bare expression string with ``eval`` in the page,
which the policy forbids (no ``'unsafe-eval'``): the tests pass arrow functions (``"() => ..."``),
which Playwright compiles itself."""

from __future__ import annotations

from typing import Any

from tests.webui.conftest import Server

WATCH = """
window.__csp = [];
document.addEventListener('securitypolicyviolation', (e) => {
  window.__csp.push(e.violatedDirective + ' ' + e.blockedURI);
});
"""


def _violations(page: Any, url: str) -> list[str]:
    page.goto(url)
    page.wait_for_load_state("load")
    return page.evaluate("window.__csp")


def test_no_page_breaks_the_policy(page: Any, server: Server) -> None:
    api = server.api()
    exp = api.post(
        "/api/experiments", json={"name": "csp", "algorithms": ["RandomPolicy"], "seeds": [0]}
    ).json()
    run_id = exp["runs"][0]["id"]
    page.add_init_script(WATCH)
    for path in ("/", "/runs", "/launch", f"/experiments/{exp['id']}", f"/runs/{run_id}"):
        assert _violations(page, server.url + path) == [], path
        response = page.request.get(server.url + path)
        assert "frame-ancestors 'none'" in response.headers["content-security-policy"]
    # The dashboard's scripts ran: the run page filled in the run's algorithm.
    page.goto(f"{server.url}/runs/{run_id}")
    page.wait_for_function("() => document.body.innerText.includes('RandomPolicy')")


def test_the_api_docs_page_is_not_blocked_by_the_policy(browser: Any, server: Server) -> None:
    """Its inline start-up script runs (``DOCS_CSP``). Here Swagger UI's bundle cannot load
    (no network: until it is vendored it comes from a CDN), so the start-up script failing on
    ``SwaggerUIBundle`` is what shows that it ran; vendored, the page draws."""
    context = browser.new_context()
    try:
        page = context.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.add_init_script(WATCH)
        assert _violations(page, server.url + "/docs") == []
        drawn = page.evaluate("typeof window.SwaggerUIBundle !== 'undefined'")
        assert drawn or errors == ["SwaggerUIBundle is not defined"], errors
        assert _violations(page, server.url + "/redoc") == []
    finally:
        context.close()
