"""Logging in to the dashboard: a login link's one-time code, and ``?token=`` on any page.

``/login?code=...`` (the link ``impb serve`` and ``impb token login`` print) spends the code once
for a session token (``Settings.login_session_seconds``) that only ever lives in the HttpOnly
cookie: the browser's history keeps a spent code, nothing reusable.

``?token=`` is the one query parameter every page accepts: the token is checked first; valid, it
becomes the cookie and the browser is sent (303) to the same address without it, the other
parameters kept, so an address worth sharing never carries a credential; wrong (unknown, expired,
revoked), no cookie is set and the page says so. Either way a login arriving from another site
(``Sec-Fetch-Site: cross-site``) is refused before anything is checked or spent: a link on a
foreign page cannot log a person in under someone else's token.
"""

from __future__ import annotations

from datetime import timedelta
from urllib.parse import urlencode

from fastapi import APIRouter, Request
from fastapi.responses import RedirectResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import QueryParams
from starlette.types import ASGIApp, Receive, Scope, Send

from server.api.deps import COOKIE
from server.auth import Principal, authenticate, exchange_login_code
from server.db.session import utcnow
from server.errors import Unauthorized
from webui.pages import _page

router = APIRouter(include_in_schema=False)

NOT_PAGES = ("/api/", "/static/", "/docs", "/redoc", "/openapi.json")
NO_STORE = {"Cache-Control": "no-store", "Referrer-Policy": "no-referrer"}


def _cross_site(request: Request) -> bool:
    return request.headers.get("sec-fetch-site", "").lower() == "cross-site"


def _problem(request: Request, heading: str, problem: str, status: int) -> Response:
    resp = _page(request, "login.html", "", heading=heading, problem=problem)
    resp.status_code = status
    resp.headers.update(NO_STORE)
    return resp


def _refuse_cross_site(request: Request) -> Response:
    return _problem(
        request,
        "Login refused",
        "This login link was opened from another site, so it was not used: paste it into "
        "the address bar yourself.",
        403,
    )


def _logged_in(request: Request, location: str, token: str, principal: Principal) -> Response:
    resp = RedirectResponse(location, status_code=303, headers=NO_STORE)
    max_age = None
    if principal.expires_at is not None:
        max_age = max(0, int((principal.expires_at - utcnow()) / timedelta(seconds=1)))
    resp.set_cookie(
        COOKIE,
        token,
        max_age=max_age,
        path="/",
        httponly=True,
        samesite="strict",
        secure=request.url.scheme == "https",
    )
    return resp


def _token_login(request: Request) -> Response:
    params = QueryParams(request.scope.get("query_string", b""))
    if _cross_site(request):
        return _refuse_cross_site(request)
    token = params.get("token", "")
    try:
        principal = authenticate(request.app.state.db, token.strip() or None)
    except Unauthorized as exc:
        reason = "no token was given" if not token.strip() else exc.message
        return _problem(
            request, "Wrong token", f"The token in this address is wrong: {reason}.", 401
        )
    rest = urlencode([(k, v) for k, v in params.multi_items() if k != "token"])
    location = request.url.path + (f"?{rest}" if rest else "")
    return _logged_in(request, location, token.strip(), principal)


class QueryTokenLogin:
    """ASGI middleware: a page request (GET or HEAD, not the API or static files) carrying
    ``?token=`` is answered here (the redirect or the wrong-token page), never by the page."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (
            scope["type"] == "http"
            and scope["method"] in ("GET", "HEAD")
            and not scope["path"].startswith(NOT_PAGES)
            and "token" in QueryParams(scope.get("query_string", b""))
        ):
            request = Request(scope, receive)
            response = await run_in_threadpool(_token_login, request)
            await response(scope, receive, send)
            return
        await self.app(scope, receive, send)


@router.get("/login", response_model=None)
def login(request: Request, code: str | None = None) -> Response:
    """Spend a login link's one-time code for the cookie, then go to the experiments."""
    if _cross_site(request):
        return _refuse_cross_site(request)
    if not code:
        return _problem(request, "Log in", "This address carries no login code.", 401)
    settings = request.app.state.settings
    try:
        token, principal = exchange_login_code(
            request.app.state.db, code, settings.login_session_seconds
        )
    except Unauthorized as exc:
        return _problem(
            request, "Login link refused", f"{exc.message[:1].upper()}{exc.message[1:]}.", 401
        )
    return _logged_in(request, "/", token, principal)
