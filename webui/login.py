"""Logging in to and out of the dashboard: a login link's one-time code, never a token.

``/login?code=...`` (the link ``impb serve`` and ``impb token login`` print) spends the code once
for a session token (``Settings.login_session_seconds``) that only ever lives in the HttpOnly
cookie: the browser's history keeps a spent code, nothing reusable. A login arriving from another
site (``Sec-Fetch-Site: cross-site``) is refused before the code is spent: a link on a foreign
page cannot log a person in under someone else's session.

``?token=`` on a page is refused (400) with a page saying how to log in, before the token is
looked up: an address stays whole in the browser's history (a redirect only clears the address
bar), so a credential must never be accepted from one.

``POST /logout`` (the button on every page; ``X-Requested-With: impb``, which a cross-site form
cannot send) revokes the cookie's session token (``server.stores.auth.end_session``: a copied cookie
stops working too), clears the cookie, and the browser goes to ``/logged-out``, which says how to
log in again.
"""

from __future__ import annotations

from datetime import timedelta

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, RedirectResponse, Response
from pydantic import BaseModel
from starlette.datastructures import QueryParams
from starlette.types import ASGIApp, Receive, Scope, Send

from server.api.deps import COOKIE, CSRF_HEADER, CSRF_VALUE
from server.db.session import utcnow
from server.errors import Unauthorized
from server.stores.auth import Principal, end_session, exchange_login_code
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


def _token_refused(request: Request) -> Response:
    return _problem(
        request,
        "Tokens are not accepted in an address",
        "This address carries an API token (?token=), which the dashboard does not accept: "
        "the browser's history keeps the whole address. Nothing was checked and no cookie was "
        "set; if the token is real, consider revoking it (impb token revoke). Log in with a "
        "login link instead: impb token login on the server's machine, or impb token login "
        "--server URL from another.",
        400,
    )


class QueryTokenRefusal:
    """ASGI middleware: a page request (GET or HEAD, not the API or static files) carrying
    ``?token=`` is answered here with the refusal page, never by the page."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (
            scope["type"] == "http"
            and scope["method"] in ("GET", "HEAD")
            and not scope["path"].startswith(NOT_PAGES)
            and "token" in QueryParams(scope.get("query_string", b""))
        ):
            response = _token_refused(Request(scope, receive))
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


class LoggedOut(BaseModel):
    """What ``POST /logout`` did: ``revoked``, the session token it revoked (its id); ``kept``,
    the API token the cookie held, dropped from the browser but not revoked."""

    revoked: int | None
    kept: int | None


def _csrf_refusal(request: Request) -> str | None:
    if _cross_site(request):
        return "a logout from another site is refused"
    if request.headers.get(CSRF_HEADER, "").lower() != CSRF_VALUE:
        return (
            "a logout must send X-Requested-With: impb (cross-site request protection): "
            "use the dashboard's Log out button"
        )
    return None


@router.post("/logout", response_model=None)
def logout(request: Request) -> Response:
    """Revoke the cookie's session token and clear the cookie (the cookie need not be valid
    any more: a refused one is cleared all the same)."""
    refused = _csrf_refusal(request)
    if refused is not None:
        return JSONResponse({"detail": refused, "code": "forbidden"}, 403, headers=NO_STORE)
    ended = end_session(request.app.state.db, request.cookies.get(COOKIE))
    body = LoggedOut(
        revoked=ended.revoked.token_id if ended.revoked else None,
        kept=ended.kept.token_id if ended.kept else None,
    )
    resp = JSONResponse(body.model_dump(), headers=NO_STORE)
    resp.delete_cookie(
        COOKIE,
        path="/",
        httponly=True,
        samesite="strict",
        secure=request.url.scheme == "https",
    )
    return resp


@router.get("/logged-out", response_model=None)
def logged_out(request: Request, kept: str | None = None) -> Response:
    """Where the Log out button lands: how to log in again (and, when the cookie held an API
    token, that it was not revoked)."""
    shown = kept if kept is not None and kept.isdigit() and len(kept) <= 12 else None
    resp = _page(request, "logged_out.html", "", kept=shown)
    resp.headers.update(NO_STORE)
    return resp
