"""NUL and text that is not UTF-8, anywhere in a request: a 422 naming the field, the same on
SQLite and PostgreSQL, and nothing stored. Unrefused, a NUL in a worker's name is stored by
SQLite and refused by PostgreSQL's driver, which the database layer answers 503 "database
unavailable" (a false outage signal a worker retries). A real uvicorn on loopback, over both
backends.
"""

from __future__ import annotations

import socket
from urllib.parse import urlsplit

import httpx
import pytest

from tests.helpers.live_client import claim, client
from tests.helpers.live_server import LiveServer
from worker.protocol import PROTOCOL_VERSION

SMALL = {"iterations": 5, "evaluation": {"early": [0], "every": 5, "analysis_goals": 0}}


def _refused(r: httpx.Response, loc: list, kind: str) -> None:
    assert r.status_code == 422, (r.status_code, r.text[:300])
    body = r.json()
    assert body["code"] == "invalid"
    assert body["detail"][0]["loc"] == loc, body
    assert body["detail"][0]["type"] == kind, body


def test_a_nul_in_a_name_is_422_on_both_backends(
    live_server: LiveServer, admin_token: str, worker_token: str
) -> None:
    admin, worker = client(live_server.url, admin_token), client(live_server.url, worker_token)
    claim_body = {"worker": "w\x00", "host": "h", "protocol": PROTOCOL_VERSION}
    _refused(worker.post("/api/worker/claim", json=claim_body), ["body", "worker"], "string_nul")
    claim_body = {"worker": "w", "host": "h\x00", "protocol": PROTOCOL_VERSION}
    _refused(worker.post("/api/worker/claim", json=claim_body), ["body", "host"], "string_nul")
    exp = {"name": "e\x00", "algorithms": ["RandomPolicy"], "seeds": [0], "settings": SMALL}
    _refused(admin.post("/api/experiments", json=exp), ["body", "name"], "string_nul")
    _refused(
        admin.post("/api/tokens", json={"name": "t\x00", "scope": "worker"}),
        ["body", "name"],
        "string_nul",
    )
    assert worker.get("/api/workers").json() == []  # nothing stored
    assert admin.get("/api/experiments").json()["total"] == 0

    created = admin.post(
        "/api/runs", json={"settings": {"algorithm": "RandomPolicy", **SMALL}}
    ).json()
    a = claim(worker, "w")
    lease = a["lease_id"]
    run = f"/api/worker/runs/{a['run_id']}"
    _refused(
        worker.put(f"{run}/log", json={"lease_id": lease, "text": "line\x00"}),
        ["body", "text"],
        "string_nul",
    )
    _refused(
        worker.post(f"{run}/fail", json={"lease_id": lease, "error": "boom\x00"}),
        ["body", "error"],
        "string_nul",
    )
    beat = {"lease_id": lease, "iteration": 1, "errors": {"Omega0\x00": 1.0}}
    _refused(
        worker.post(f"{run}/heartbeat", json=beat), ["body", "errors", "Omega0\x00"], "string_nul"
    )
    _refused(
        admin.patch(f"/api/runs/{created['id']}", json={"tags": ["ok", "x\x00"]}),
        ["body", "tags", 1],
        "string_nul",
    )
    got = admin.get(f"/api/runs/{created['id']}").json()
    assert got["status"] == "running" and got["tags"] == [] and got["error"] is None
    assert admin.get(f"/api/runs/{created['id']}/log").status_code == 404  # no log stored


@pytest.mark.parametrize(
    ("query", "loc", "kind"),
    [
        ("q=%00", ["query", "q"], "string_nul"),
        ("tag=a%00b", ["query", "tag"], "string_nul"),
        ("sort=%00", ["query", "sort"], "string_nul"),
        ("learner.progress=%00", ["query", "learner.progress"], "string_nul"),
        ("learner.pro%00gress=memory", ["query", "learner.pro\x00gress"], "string_nul"),
        ("q=%ED%A0%80", ["query", "q"], "string_unicode"),  # a lone surrogate, UTF-8'd
        ("tag=%FF", ["query", "tag"], "string_unicode"),
        ("%ED%B0%80=1", ["query", "\ufffd\ufffd\ufffd"], "string_unicode"),
    ],
)
def test_nul_or_bad_unicode_in_the_query_is_422_naming_the_parameter(
    live_server: LiveServer, admin_token: str, query: str, loc: list, kind: str
) -> None:
    """On every route, before the route reads it (Starlette decodes a lone surrogate to three
    replacement characters, which a route would search for)."""
    api = client(live_server.url, admin_token)
    for path in ("/api/runs", "/api/experiments", "/api/workers", "/runs"):
        _refused(api.get(f"{path}?{query}"), loc, kind)


@pytest.mark.parametrize(
    "path", ["/api/runs/1%00", "/api/runs/%ED%A0%80/curves", "/runs/%00", "/experiments/%FF"]
)
def test_nul_or_bad_unicode_in_the_path_is_422(
    live_server: LiveServer, admin_token: str, path: str
) -> None:
    api = client(live_server.url, admin_token)
    r = api.get(path)
    _refused(r, ["path"], "string_nul" if "%00" in path else "string_unicode")


def test_bad_unicode_in_a_header_is_422_naming_it(
    live_server: LiveServer, admin_token: str, worker_token: str
) -> None:
    """A lease id header of a UTF-8'd lone surrogate; a worker name that is not percent-encoded
    UTF-8, or holds a NUL; a header holding a NUL (sent raw: httpx refuses to) is refused by the
    HTTP parser itself, never a 5xx."""
    admin = client(live_server.url, admin_token)
    admin.post("/api/runs", json={"settings": {"algorithm": "RandomPolicy", **SMALL}})
    worker = client(live_server.url, worker_token)
    a = claim(worker, "w")
    run = f"/api/worker/runs/{a['run_id']}"
    r = worker.post(f"{run}/checkpoint/discard", headers={"X-Lease-Id": b"\xed\xa0\x80"})
    _refused(r, ["header", "x-lease-id"], "string_unicode")
    beat = {"lease_id": a["lease_id"]}
    for name, kind in (("%ED%A0%80", "string_unicode"), ("w%00", "string_nul")):
        r = worker.post(f"{run}/heartbeat", json=beat, headers={"X-Worker-Name": name})
        _refused(r, ["header", "x-worker-name"], kind)
    assert worker.post(f"{run}/heartbeat", json=beat).status_code == 200  # the lease is fine

    url = urlsplit(live_server.url)
    with socket.create_connection((url.hostname, url.port), timeout=30) as sock:
        sock.sendall(
            b"GET /api/runs HTTP/1.1\r\nHost: x\r\n"
            + f"Authorization: Bearer {admin_token}\r\n".encode()
            + b"X-Note: a\x00b\r\nConnection: close\r\n\r\n"
        )
        answer = b""
        while chunk := sock.recv(65536):
            answer += chunk
    status = int(answer.split(b" ", 2)[1])
    assert status in (400, 422), answer[:300]
