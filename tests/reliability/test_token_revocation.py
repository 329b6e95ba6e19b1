"""Revocation is seen by every server process on one database within a second, token cache or
not: two real uvicorn processes share one SQLite file (or one PostgreSQL schema). A dashboard
logout is such a revocation (of the session token)."""

from __future__ import annotations

import time
from pathlib import Path

import httpx

from server.api.deps import COOKIE
from tests.helpers.procs import Procs

WITHIN = 1.0  # the guarantee: a revocation is seen everywhere within a second


def test_a_token_revoked_on_one_server_is_refused_by_the_other_within_a_second(
    procs: Procs, db_url: str, tmp_path: Path
) -> None:
    env = {"IMPB_DATABASE_URL": db_url}
    a = procs.server(tmp_path / "data", **env)
    b = procs.server(tmp_path / "data", **env)  # the same data directory and database
    made = a.api().post("/api/tokens", json={"name": "cluster", "scope": "worker"}).json()
    on_a, on_b = a.api(made["token"]), b.api(made["token"])
    for _ in range(3):  # trusted, and so in both processes' caches
        assert on_a.get("/api/runs").status_code == 200
        assert on_b.get("/api/runs").status_code == 200
    r = a.api().delete(f"/api/tokens/{made['id']}")
    assert r.status_code == 200 and r.json()["state"] == "revoked"
    assert on_a.get("/api/runs").status_code == 401  # the revoking process: at once
    # Any cache entry was made before the revocation committed and lasts CACHE_SECONDS from
    # then: once a second has passed, the other process must have asked the database again.
    time.sleep(WITHIN)
    refused = on_b.get("/api/runs")
    assert refused.status_code == 401, refused.text
    assert "'cluster' was revoked at" in refused.json()["detail"]


def test_impb_token_revoke_reaches_a_running_server_within_a_second(
    procs: Procs, db_url: str, tmp_path: Path
) -> None:
    from worker.cli.main import main

    srv = procs.server(tmp_path / "data", IMPB_DATABASE_URL=db_url)
    made = srv.api().post("/api/tokens", json={"name": "laptop", "scope": "admin"}).json()
    assert srv.api(made["token"]).get("/api/runs").status_code == 200
    where = ["--data-dir", str(srv.data_dir), "--database-url", db_url]
    assert main(["token", "revoke", *where, "laptop"]) == 0
    time.sleep(WITHIN)
    assert srv.api(made["token"]).get("/api/runs").status_code == 401


def test_a_dashboard_logout_on_one_server_is_refused_by_the_other_within_a_second(
    procs: Procs, db_url: str, tmp_path: Path
) -> None:
    env = {"IMPB_DATABASE_URL": db_url}
    a = procs.server(tmp_path / "data", **env)
    b = procs.server(tmp_path / "data", **env)
    made = a.api().post("/api/login-codes")
    assert made.status_code == 201, made.text
    with httpx.Client(base_url=a.url, timeout=30) as browser:
        assert browser.get(made.json()["url"]).status_code == 303
        session = browser.cookies[COOKIE]
        copied = httpx.Client(base_url=b.url, headers={"Cookie": f"{COOKIE}={session}"})
        for _ in range(3):  # trusted, and so in the other process's cache
            assert copied.get("/api/runs").status_code == 200
        out = browser.post("/logout", headers={"X-Requested-With": "impb"})
        assert out.status_code == 200 and out.json()["revoked"] is not None
        assert (
            browser.get("/api/runs", headers={"Cookie": f"{COOKIE}={session}"}).status_code == 401
        )
    time.sleep(WITHIN)
    refused = copied.get("/api/runs")
    assert refused.status_code == 401, refused.text
    assert "'dashboard login' was revoked at" in refused.json()["detail"]
    copied.close()
