"""Security: tokens on every route, their storage, scopes, the cookie, cross-site requests, and
paths that cannot leave the data directory. Against a real uvicorn server on loopback (SQLite,
and PostgreSQL when ``$IMPB_TEST_POSTGRES_URL`` is set).

Public on purpose (carry no data; everything they show is fetched with the token):
  - ``GET /api/health``                          status and version
  - the dashboard's HTML shells: ``/``, ``/runs``, ``/launch``, ``/experiments/{id}``,
    ``/runs/{id}``, and its static files under ``/static``
  - ``/login``, where a login link's one-time code is exchanged for the cookie
  - ``POST /logout`` (revokes the cookie's own session, if any) and ``/logged-out``, the page
    it lands on
  - FastAPI's ``/openapi.json``, ``/docs``, ``/redoc``
"""

from __future__ import annotations

import hashlib
import re

import httpx
import pytest
from fastapi.routing import APIRoute
from sqlalchemy import select
from starlette.routing import Mount, Route

from server.app import create_app
from server.db.models import Token
from server.stores import auth
from tests.helpers.live_server import LiveServer
from worker.protocol import PROTOCOL_VERSION

PUBLIC = {
    ("GET", "/api/health"),
    ("GET", "/"),
    ("GET", "/login"),
    ("POST", "/logout"),
    ("GET", "/logged-out"),
    ("GET", "/runs"),
    ("GET", "/launch"),
    ("GET", "/experiments/{experiment_id}"),
    ("GET", "/runs/{run_id}"),
    ("GET", "/compare"),
    ("GET", "/openapi.json"),
    ("GET", "/docs"),
    ("GET", "/redoc"),
    # a world's dashboard view: code from the world's package, like /static, never a run's data
    ("GET", "/plugins/worlds/{name}/view.js"),
}
# Not state-changing though not GET: the run page's "how would it reach this?" (a lookup).
READ_ONLY_POSTS = {"/api/runs/{run_id}/reach"}
WORKER_API = re.compile(r"^/api/worker/")


def _routes(app) -> list[tuple[str, str]]:
    """(method, path) of every route of the app, included routers walked with their prefix
    (FastAPI >= 0.16x keeps an included router as one entry with its ``original_router``)."""
    out: list[tuple[str, str]] = []

    def walk(routes, prefix: str) -> None:
        for r in routes:
            if isinstance(r, Mount):
                continue
            inner = getattr(r, "original_router", None)
            if inner is not None:
                walk(inner.routes, prefix + r.include_context.prefix)
            elif isinstance(r, APIRoute | Route):
                out.extend((m, prefix + r.path) for m in sorted(r.methods - {"HEAD"}))

    walk(app.routes, "")
    return out


def _concrete(path: str) -> str:
    return re.sub(r"\{[^}]+\}", "1", path)


@pytest.fixture
def app(settings, db):  # type: ignore[no-untyped-def]
    return create_app(settings, db)


def test_every_route_but_health_and_data_free_pages_needs_a_token(
    app, live_server: LiveServer, admin_token: str
) -> None:
    routes = _routes(app)
    assert len(routes) > 20
    assert {r for r in routes if r in PUBLIC} == PUBLIC  # the public list is exactly right
    with httpx.Client(base_url=live_server.url, timeout=30) as anon:
        for method, path in routes:
            if (method, path) in PUBLIC:
                continue
            for headers in ({}, {"Authorization": "Bearer impb_not-a-token"}):
                r = anon.request(method, _concrete(path), json={}, headers=headers)
                assert r.status_code == 401, (method, path, headers, r.status_code, r.text)
                assert r.json()["code"] == "unauthorized"
        # The public pages carry no data: a run's name never appears in them.
        api = httpx.Client(
            base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"}
        )
        exp = api.post(
            "/api/experiments",
            json={"name": "secret-name-7f3a", "algorithms": ["IM-PB"], "seeds": [0]},
        ).json()
        run_id = exp["runs"][0]["id"]
        pages = (
            "/",
            "/runs",
            f"/experiments/{exp['id']}",
            f"/runs/{run_id}",
            f"/compare?runs={run_id}",
            "/plugins/worlds/arm/view.js",
        )
        for path in pages:
            page = anon.get(path)
            assert page.status_code == 200 and "secret-name-7f3a" not in page.text


def test_tokens_are_stored_hashed_and_compared_in_constant_time(
    db, monkeypatch: pytest.MonkeyPatch
) -> None:
    token = auth.create_token(db, "t", "admin")
    with db.transaction(write=False) as s:
        rows = list(s.scalars(select(Token)))
    assert all(token not in (r.hash, r.name) for r in rows)
    assert hashlib.sha256(token.encode()).hexdigest() in {r.hash for r in rows}
    compared: list[tuple[str, str]] = []
    real = auth.hmac.compare_digest

    def spy(a: str, b: str) -> bool:
        compared.append((a, b))
        return real(a, b)

    monkeypatch.setattr(auth.hmac, "compare_digest", spy)
    db.cache_of(auth.TOKENS).clear()
    assert auth.authenticate(db, token).name == "t"
    assert compared == [(auth.hash_token(token),) * 2]
    with pytest.raises(auth.Unauthorized):
        auth.authenticate(db, token + "x")
    with pytest.raises(auth.Unauthorized):
        auth.authenticate(db, "")


def test_worker_token_claims_and_reports_but_cannot_reshape_the_queue(
    app, live_server: LiveServer, admin_token: str, worker_token: str
) -> None:
    admin = httpx.Client(
        base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"}
    )
    wk = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {worker_token}"})
    body = {"settings": {"algorithm": "RandomPolicy", "iterations": 5}}
    run = admin.post("/api/runs", json=body).json()
    other = admin.post("/api/runs", json=body).json()
    # Every state-changing route outside the worker API is refused to a worker token (but the
    # public logout, which only ever ends the cookie's own session).
    for method, path in _routes(app):
        if method == "GET" or WORKER_API.match(path) or path in READ_ONLY_POSTS:
            continue
        if (method, path) in PUBLIC:
            continue
        r = wk.request(method, _concrete(path).replace("/1/", f"/{other['id']}/"), json=body)
        assert r.status_code == 403, (method, path, r.status_code, r.text)
        assert "needs admin" in r.json()["detail"]
    # Nothing is deleted over HTTP but a token's revocation, runs and experiments (issue 13), all
    # among the routes refused just above to a worker token.
    assert {r for r in _routes(app) if r[0] == "DELETE"} == {
        ("DELETE", "/api/tokens/{token_id}"),
        ("DELETE", "/api/runs/{run_id}"),
        ("DELETE", "/api/experiments/{experiment_id}"),
    }
    # ... but it claims, heartbeats, uploads, reports.
    got = wk.post("/api/worker/claim", json={"protocol": PROTOCOL_VERSION, "worker": "w"}).json()[
        "assignment"
    ]
    assert got["run_id"] == run["id"]
    beat = wk.post(f"/api/worker/runs/{run['id']}/heartbeat", json={"lease_id": got["lease_id"]})
    assert beat.status_code == 200
    fail = wk.post(
        f"/api/worker/runs/{run['id']}/fail", json={"lease_id": got["lease_id"], "error": "x"}
    )
    assert fail.status_code == 200 and fail.json()["status"] == "failed"
    assert wk.get("/api/runs").status_code == 200  # reads are allowed
    assert admin.get(f"/api/runs/{other['id']}").json()["status"] == "queued"  # untouched


def test_session_cookie_is_httponly_samesite_and_needs_the_csrf_header(
    live_server: LiveServer,
) -> None:
    with httpx.Client(base_url=live_server.url, timeout=30) as browser:
        code = auth.create_login_code(live_server.db, 600)
        login = browser.get("/login", params={"code": code}, follow_redirects=False)
        assert login.status_code == 303 and login.headers["location"] == "/"
        cookie = login.headers["set-cookie"]
        assert "HttpOnly" in cookie and re.search(r"SameSite=strict", cookie, re.I)
        assert code not in login.headers["location"]  # dropped from the address bar
        assert browser.get("/api/runs").status_code == 200  # the cookie authenticates reads
        body = {"settings": {"algorithm": "IM-PB", "iterations": 5}}
        # A cross-site form (no custom header possible) is refused, in either encoding.
        forged = browser.post("/api/runs", json=body)
        assert forged.status_code == 403 and "X-Requested-With" in forged.json()["detail"]
        form = browser.post("/api/runs", data={"settings": "x"})
        assert form.status_code == 403
        wrong = browser.post("/api/runs", json=body, headers={"X-Requested-With": "XMLHttp"})
        assert wrong.status_code == 403
        ok = browser.post("/api/runs", json=body, headers={"X-Requested-With": "impb"})
        assert ok.status_code == 201
        cancel = browser.post(f"/api/runs/{ok.json()['id']}/cancel")
        assert cancel.status_code == 403
        assert browser.get(f"/api/runs/{ok.json()['id']}").json()["status"] == "queued"


TRAVERSALS = [
    "/static/../server/settings.py",
    "/static/%2e%2e/%2e%2e/pyproject.toml",
    "/static/..%2f..%2fpyproject.toml",
    "/static/js/..%2f..%2f..%2f..%2fserver%2fauth.py",
    "/static/%2e%2e%2f%2e%2e%2fdata%2ftoken",
    "/static//etc/passwd",
    "/static/..\\..\\pyproject.toml",
]


def test_no_route_reads_outside_its_directory(live_server: LiveServer, admin_token: str) -> None:
    token_file = live_server.settings.token_file
    token_file.parent.mkdir(parents=True, exist_ok=True)
    token_file.write_text("impb_secret-in-the-data-dir\n")
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    run = api.post("/api/runs", json={"settings": {"algorithm": "IM-PB", "iterations": 5}}).json()
    leaks = ("impb_secret", "root:x:0", "[build-system]", "IMPB_", "def ")
    for path in TRAVERSALS:
        r = api.get(path)
        assert r.status_code in (400, 404), (path, r.status_code)
        assert not any(s in r.text for s in leaks), path
    # Names and formats are validated against fixed lists; ids are integers.
    for path, params in [
        (f"/api/runs/{run['id']}/episodes", {"format": "../../token"}),
        (f"/api/runs/{run['id']}/episodes", {"format": "npz/../../../etc/passwd"}),
        (f"/api/runs/{run['id']}/scatter", {"space": "../../token"}),
        ("/api/runs/..%2f..%2ftoken/episodes", {}),
        ("/api/experiments/..%2Ftoken/curves.csv", {}),
        ("/runs/..%2f..%2fetc%2fpasswd", {}),
    ]:
        r = api.get(path, params=params)
        assert 400 <= r.status_code < 500, (path, params, r.status_code)
        assert not any(s in r.text for s in leaks), (path, params)
    export = api.get(f"/api/runs/{run['id']}/episodes", params={"format": "csv"})
    assert export.headers["content-disposition"] == (
        f'attachment; filename="run-{run["id"]}-episodes.csv"'
    )
