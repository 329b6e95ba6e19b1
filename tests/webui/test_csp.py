"""The dashboard and the API documentation work under the Content-Security-Policy
(``server.http.headers``): in headless Chromium, no page reports a CSP violation, and the
dashboard's scripts still draw (its own tests in ``test_browser.py`` run under the same policy).

Playwright's ``wait_for_function`` evaluates a bare expression string with ``eval`` in the page,
which the policy forbids (no ``'unsafe-eval'``): the tests pass arrow functions (``"() => ..."``),
which Playwright compiles itself."""

from __future__ import annotations

from typing import Any

from tests.helpers.browser import Server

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


def test_the_api_docs_pages_draw_under_the_policy(browser: Any, server: Server) -> None:
    """The vendored Swagger UI and ReDoc draw under ``DOCS_CSP`` (scripts from the server only;
    inline styles and a ``blob:`` worker for the bundles): no violation, no page error."""
    context = browser.new_context()
    try:
        page = context.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.add_init_script(WATCH)
        page.goto(server.url + "/docs")
        page.locator(".swagger-ui .opblock").first.wait_for()
        assert page.evaluate("window.__csp") == []
        page.goto(server.url + "/redoc")
        page.wait_for_selector("#api-docs[data-loaded=true]", timeout=30000)
        page.locator("h2", has_text="Create Run").first.wait_for()
        assert page.evaluate("window.__csp") == []
        assert errors == [], errors
        policy = page.request.get(server.url + "/docs").headers["content-security-policy"]
        assert (
            "script-src 'self';" in policy and "unsafe-inline" not in policy.split("style-src")[0]
        )
    finally:
        context.close()
