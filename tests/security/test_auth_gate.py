"""Authentication before the body (``server.http.gate``) and the per-route body limits
(``server.http.limits``), against real uvicorn servers on loopback.

Without a valid token nothing of the body is read: shown without any clock by a client that asks
``Expect: 100-continue`` (the server answers 401 instead of inviting the body), and by the server
process's peak memory (``VmHWM``) staying flat while it answers 60 MB bodies.
"""

from __future__ import annotations

import socket
import threading
from pathlib import Path

import httpx
import pytest

from bench.synthetic import records
from server.stores import auth
from tests.helpers.live_server import LiveServer
from tests.helpers.procs import Procs
from worker.protocol import PROTOCOL_VERSION, EpisodeBatch
from worker.settings import RunSettings

MB = 1_000_000


def _raw_head(url: str, head: str) -> str:
    """Send request headers only (no body) and return the first response line."""
    host, port = url.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port)), timeout=30) as sock:
        sock.sendall(head.encode())
        data = b""
        while b"\r\n" not in data:
            chunk = sock.recv(4096)
            if not chunk:
                break
            data += chunk
    return data.split(b"\r\n", 1)[0].decode()


@pytest.mark.parametrize("auth", ["", "Authorization: Bearer impb_wrong\r\n"])
@pytest.mark.parametrize(
    "target", ["POST /api/runs", "PUT /api/worker/runs/1/episodes/0", "POST /api/worker/claim"]
)
def test_without_a_valid_token_the_body_is_not_even_invited(
    live_server: LiveServer, auth: str, target: str
) -> None:
    """Today's code answered ``100 Continue`` (FastAPI reads the body before the token)."""
    line = _raw_head(
        live_server.url,
        f"{target} HTTP/1.1\r\nHost: x\r\n{auth}Content-Type: application/json\r\n"
        f"Content-Length: {60 * MB}\r\nExpect: 100-continue\r\n\r\n",
    )
    assert line.startswith("HTTP/1.1 401"), line


def test_a_valid_token_is_invited_to_send(live_server: LiveServer, admin_token: str) -> None:
    line = _raw_head(
        live_server.url,
        f"POST /api/runs HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {admin_token}\r\n"
        "Content-Type: application/json\r\nContent-Length: 20\r\nExpect: 100-continue\r\n\r\n",
    )
    assert line.startswith("HTTP/1.1 100"), line


@pytest.mark.parametrize(
    "body",
    [b"{not json", b'{"settings": {"algorithm": "IM-PB", "iterations": NaN}}', b"\xff\xfe", b""],
)
@pytest.mark.parametrize("headers", [{}, {"Authorization": "Bearer impb_wrong"}])
def test_a_bad_token_is_401_whatever_the_body(
    live_server: LiveServer, body: bytes, headers: dict[str, str]
) -> None:
    with httpx.Client(base_url=live_server.url, timeout=30) as anon:
        for method, path in [("POST", "/api/runs"), ("POST", "/api/worker/runs/1/complete")]:
            r = anon.request(
                method, path, content=body, headers={**headers, "Content-Type": "application/json"}
            )
            assert r.status_code == 401, (path, body, r.status_code, r.text)
            assert r.json()["code"] == "unauthorized"
        big = anon.post("/api/runs", content=b"x" * (2 * MB), headers=headers)
        assert big.status_code == 401  # not 413: who asks comes first


def _peak_rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    raise AssertionError("no VmHWM")


def test_60_mb_bodies_without_a_token_are_answered_without_buffering(tmp_path: Path) -> None:
    """Four at once, to a JSON route and to the upload route: each gets its 401 and the
    server's peak memory grows by far less than one body (it was ~0.5 GB each)."""
    procs = Procs(tmp_path)
    try:
        srv = procs.server()
        assert srv.proc is not None
        api = srv.api()
        assert api.get("/api/runs").status_code == 200  # warm: imports and first query done
        before = _peak_rss_kb(srv.proc.pid)
        body = b'{"settings": {"algorithm": "IM-PB"}, "pad": "' + b"x" * (60 * MB) + b'"}'
        statuses: list[int] = []

        def send(path: str) -> None:
            with httpx.Client(base_url=srv.url, timeout=120) as anon:
                statuses.append(anon.post(path, content=body).status_code)

        threads = [
            threading.Thread(target=send, args=(p,))
            for p in ["/api/runs", "/api/experiments", "/api/worker/runs/1/episodes/0"] * 2
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        after = _peak_rss_kb(srv.proc.pid)
        assert statuses == [401] * len(threads)
        assert after - before < 20_000, (before, after)  # kB; one body alone is 60,000
        assert api.get("/api/health").status_code == 200
    finally:
        procs.close()


def test_json_routes_take_a_small_body_the_run_data_routes_a_large_one(
    live_server: LiveServer, admin_token: str
) -> None:
    api = httpx.Client(
        base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"}, timeout=60
    )
    assert live_server.settings.max_small_body_bytes == 1024 * 1024
    pad = "y" * (1024 * 1024)
    r = api.post("/api/runs", json={"settings": {"algorithm": "IM-PB"}, "x": pad})
    assert r.status_code == 413 and "IMPB_MAX_SMALL_BODY_BYTES" in r.json()["detail"]
    r = api.post("/api/worker/claim", json={"worker": "w", "x": pad})
    assert r.status_code == 413
    run = api.post("/api/runs", json={"settings": {"algorithm": "IM-PB", "iterations": 5}})
    assert run.status_code == 201
    a = api.post("/api/worker/claim", json={"worker": "w", "protocol": PROTOCOL_VERSION})
    a = a.json()["assignment"]
    lease = {"X-Lease-Id": a["lease_id"]}
    # A 2 MB upload and a 2 MB completion report are read and judged on their content.
    up = api.put(
        f"/api/worker/runs/{a['run_id']}/episodes/0",
        content=b"\0" * (2 * MB),
        headers={**lease, "Content-Type": "application/octet-stream"},
    )
    assert up.status_code == 422, up.text  # not a batch, but not too large
    report = {"lease_id": a["lease_id"], "iterations_done": 5, "seconds": 1.0, "pad": pad * 2}
    done = api.post(f"/api/worker/runs/{a['run_id']}/complete", json=report)
    assert done.status_code not in (413, 500), done.text
    batch = EpisodeBatch.from_records(records(RunSettings.model_validate(a["settings"]), 0, 5))
    ok = api.put(
        f"/api/worker/runs/{a['run_id']}/episodes/0",
        content=batch.to_bytes(),
        headers={**lease, "Content-Type": "application/octet-stream"},
    )
    assert ok.status_code == 200, ok.text
    # Sent again without a content type: binary, not judged as JSON (re-sending is accepted).
    again = api.put(
        f"/api/worker/runs/{a['run_id']}/episodes/0", content=batch.to_bytes(), headers=lease
    )
    assert again.status_code == 200, again.text


def test_the_dashboard_cookie_still_authenticates_its_json_calls(live_server: LiveServer) -> None:
    with httpx.Client(base_url=live_server.url, timeout=30) as browser:
        browser.get("/login", params={"code": auth.create_login_code(live_server.db, 600)})
        assert browser.cookies.get("impb_token")
        for path in ("/api/ui/spaces", "/api/ui/settings-schema", "/api/runs", "/api/workers"):
            assert browser.get(path).status_code == 200, path
        created = browser.post(
            "/api/runs",
            json={"settings": {"algorithm": "IM-PB", "iterations": 5}},
            headers={"X-Requested-With": "impb"},
        )
        assert created.status_code == 201
        reach = browser.post(
            f"/api/runs/{created.json()['id']}/reach",
            json={"space": 0, "goal": [0.1, 0.2, 0.0]},
            headers={"X-Requested-With": "impb"},
        )
        assert reach.status_code != 401, reach.text
        # Without the cross-site header: refused before the body, as before.
        forged = browser.post("/api/runs", content=b"{not json")
        assert forged.status_code == 403 and "X-Requested-With" in forged.json()["detail"]
