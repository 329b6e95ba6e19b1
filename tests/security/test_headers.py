"""Security headers on every response and HEAD wherever GET is (``server.http.headers``), against a
real uvicorn on loopback: every GET route of the app (pages, API, documentation, static files)
and the service's error answers (401, 403, 404, 405, 413, 422)."""

from __future__ import annotations

import re

import httpx
import pytest
from fastapi.routing import APIRoute
from starlette.routing import Route

from server.app import create_app
from tests.helpers.live_server import LiveServer

EXPECTED = {
    "x-content-type-options": "nosniff",
    "referrer-policy": "no-referrer",
    "x-frame-options": "DENY",
}


def _check(r: httpx.Response) -> None:
    for name, value in EXPECTED.items():
        assert r.headers.get(name) == value, (r.request.method, r.request.url, name, r.headers)
    csp = r.headers.get("content-security-policy", "")
    assert "frame-ancestors 'none'" in csp and "default-src 'self'" in csp, (r.request.url, csp)


def _get_paths(app) -> list[str]:  # type: ignore[no-untyped-def]
    out = []

    def walk(routes, prefix: str) -> None:  # type: ignore[no-untyped-def]
        for r in routes:
            inner = getattr(r, "original_router", None)
            if inner is not None:
                walk(inner.routes, prefix + r.include_context.prefix)
            elif isinstance(r, APIRoute | Route) and "GET" in (r.methods or ()):
                out.append(prefix + r.path)

    walk(app.routes, "")
    return out


@pytest.fixture
def run_id(live_server: LiveServer, admin_token: str) -> int:
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    exp = api.post("/api/experiments", json={"name": "h", "algorithms": ["IM-PB"], "seeds": [0]})
    return exp.json()["runs"][0]["id"]


def test_every_get_route_answers_head_and_carries_the_headers(
    live_server: LiveServer,
    admin_token: str,
    run_id: int,
    settings,
    db,  # type: ignore[no-untyped-def]
) -> None:
    paths = _get_paths(create_app(settings, db))
    assert len(paths) > 20 and "/" in paths and "/docs" in paths
    auth = {"Authorization": f"Bearer {admin_token}"}
    with httpx.Client(base_url=live_server.url, timeout=60) as client:
        for path in [*paths, "/static/js/common.js", "/static/css/impb.css"]:
            concrete = re.sub(r"\{[^}]+\}", str(run_id), path)
            get = client.get(concrete, headers=auth)
            head = client.head(concrete, headers=auth)
            assert head.status_code == get.status_code != 405, (path, head.status_code)
            assert head.content == b"", path
            assert head.headers.get("content-type") == get.headers.get("content-type"), path
            if "content-length" in get.headers:
                assert head.headers["content-length"] == get.headers["content-length"], path
            _check(get)
            _check(head)
        # Anonymous HEAD: pages are public shells, the API needs a token.
        assert client.head("/").status_code == 200
        assert client.head("/api/runs").status_code == 401


def test_error_answers_carry_the_headers_too(
    live_server: LiveServer, admin_token: str, worker_token: str
) -> None:
    with httpx.Client(base_url=live_server.url, timeout=30) as client:
        admin = {"Authorization": f"Bearer {admin_token}"}
        cases = [
            (client.get("/api/runs"), 401),
            (
                client.post(
                    "/api/runs", json={}, headers={"Authorization": f"Bearer {worker_token}"}
                ),
                403,
            ),
            (client.get("/api/runs/999999", headers=admin), 404),
            (client.get("/no/such/page"), 404),
            (client.delete("/api/runs", headers=admin), 405),
            (client.post("/api/runs", content=b"x" * (2 * 1024 * 1024), headers=admin), 413),
            (client.post("/api/runs", content=b'{"a": NaN}', headers=admin), 422),
            (client.post("/api/runs", json={"settings": {}}, headers=admin), 422),
        ]
        for r, status in cases:
            assert r.status_code == status, (r.request.url, r.status_code, r.text)
            _check(r)


def test_no_page_allows_inline_scripts_the_docs_only_their_styles_and_worker(
    live_server: LiveServer,
) -> None:
    with httpx.Client(base_url=live_server.url, timeout=30) as client:
        page = client.get("/").headers["content-security-policy"]
        assert "script-src 'self';" in page and "unsafe-inline" not in page
        assert "unsafe-eval" not in page
        for path in ("/docs", "/redoc"):  # the vendored Swagger UI and ReDoc
            docs = client.get(path).headers["content-security-policy"]
            assert "script-src 'self';" in docs and "frame-ancestors 'none'" in docs
            assert "style-src 'self' 'unsafe-inline'" in docs and "worker-src 'self' blob:" in docs
            assert "http" not in docs and "unsafe-eval" not in docs  # no CDN, no eval
