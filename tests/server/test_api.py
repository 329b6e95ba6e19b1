"""The REST API through its ASGI app: auth, validation, 404s, sweeps, aggregation, exports."""

from __future__ import annotations

import json
from collections.abc import Iterator

import numpy as np
import pytest
from fastapi.testclient import TestClient

from bench.synthetic import records
from server.app import create_app
from server.db.session import Database
from server.settings import Settings
from server.stores.auth import create_login_code
from tests.helpers.live_client import finish_next
from worker.protocol import PROTOCOL_VERSION, EpisodeBatch
from worker.settings import RunSettings

SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


@pytest.fixture
def client(settings: Settings, db: Database, admin_token: str) -> Iterator[TestClient]:
    with TestClient(create_app(settings, db)) as c:
        c.headers["Authorization"] = f"Bearer {admin_token}"
        yield c


def test_health_needs_no_token_and_everything_else_does(client: TestClient) -> None:
    bare = TestClient(client.app)
    assert bare.get("/api/health").json()["status"] == "ok"
    for method, path in [
        ("GET", "/api/runs"),
        ("POST", "/api/runs"),
        ("GET", "/api/workers"),
        ("POST", "/api/worker/claim"),
        ("GET", "/api/experiments/1/curves"),
    ]:
        r = bare.request(method, path)
        assert r.status_code == 401, (path, r.text)
        assert r.json()["code"] == "unauthorized"
    r = bare.get("/api/runs", headers={"Authorization": "Bearer impb_wrong"})
    assert r.status_code == 401 and r.json()["detail"] == "invalid token"


def test_worker_scope_may_claim_but_not_create_or_cancel(client: TestClient, worker_token: str):
    run = client.post("/api/runs", json={"settings": {"algorithm": "IM-PB"}}).json()
    h = {"Authorization": f"Bearer {worker_token}"}
    assert (
        client.post("/api/runs", json={"settings": {"algorithm": "IM-PB"}}, headers=h).status_code
        == 403
    )
    assert client.post(f"/api/runs/{run['id']}/cancel", headers=h).status_code == 403
    got = client.post(
        "/api/worker/claim", json={"protocol": PROTOCOL_VERSION, "worker": "node1"}, headers=h
    ).json()
    assert got["assignment"]["run_id"] == run["id"]
    assert client.get(f"/api/runs/{run['id']}", headers=h).json()["status"] == "running"


def test_malformed_bodies_get_422_naming_the_field(client: TestClient) -> None:
    r = client.post("/api/runs", json={"settings": {"algorithm": "IM-PB", "iterations": -5}})
    assert r.status_code == 422
    assert ["body", "settings", "iterations"] in [e["loc"] for e in r.json()["detail"]]
    r = client.post("/api/runs", json={"settings": {"algorithm": "Nope"}})
    assert r.status_code == 422 and "algorithm" in json.dumps(r.json())
    r = client.post(
        "/api/runs", json={"settings": {"algorithm": "IM-PB", "learner": {"p_mode1": 0.9}}}
    )
    assert r.status_code == 422 and "p_mode1" in json.dumps(r.json())
    r = client.post("/api/runs", content=b"{not json", headers={"Content-Type": "application/json"})
    assert r.status_code == 422
    r = client.post(
        "/api/experiments", json={"name": "x", "algorithms": ["IM-PB", "IM-PB"], "seeds": [0]}
    )
    assert r.status_code == 422 and "algorithms" in json.dumps(r.json())
    assert client.get("/api/runs", params={"status": "sleeping"}).status_code == 422
    assert client.get("/api/runs", params={"limit": 0}).status_code == 422
    r = client.post("/api/worker/claim", json={})
    assert r.status_code == 422 and "worker" in json.dumps(r.json())


def test_unknown_ids_get_404(client: TestClient) -> None:
    for path in [
        "/api/runs/999",
        "/api/runs/999/curves",
        "/api/runs/999/analysis",
        "/api/runs/999/regions",
        "/api/runs/999/episodes",
        "/api/experiments/999",
        "/api/experiments/999/curves",
        "/api/experiments/999/histograms",
        "/api/experiments/999/curves.csv",
    ]:
        r = client.get(path)
        assert r.status_code == 404, (path, r.text)
        assert r.json()["code"] == "not_found"
    assert client.post("/api/runs/999/cancel").status_code == 404
    assert client.post("/api/worker/runs/999/heartbeat", json={"lease_id": "x"}).status_code == 404
    r = client.post("/api/runs", json={"settings": {"algorithm": "IM-PB"}, "experiment_id": 999})
    assert r.status_code == 404
    run = client.post("/api/runs", json={"settings": {"algorithm": "IM-PB"}}).json()
    assert client.get(f"/api/runs/{run['id']}/curves").status_code == 404  # not finished yet


def test_sweep_list_filter_paginate(client: TestClient) -> None:
    body = {
        "name": "sweep",
        "algorithms": ["RandomPolicy", "IM-PB"],
        "seeds": [1, 2, 3],
        "settings": SMALL,
    }
    r = client.post("/api/experiments", json=body)
    assert r.status_code == 201, r.text
    exp = r.json()
    assert len(exp["runs"]) == 6 and exp["status_counts"] == {"queued": 6}
    assert {(x["algorithm"], x["seed"]) for x in exp["runs"]} == {
        (a, s) for a in body["algorithms"] for s in body["seeds"]
    }
    page = client.get(
        "/api/runs",
        params={"experiment_id": exp["id"], "algorithm": "IM-PB", "limit": 2, "offset": 1},
    ).json()
    assert page["total"] == 3 and [x["seed"] for x in page["items"]] == [2, 3]
    assert client.get("/api/runs", params={"status": "running"}).json()["total"] == 0
    detail = client.get(f"/api/runs/{exp['runs'][0]['id']}").json()
    assert detail["settings"]["iterations"] == 30 and detail["settings"]["seed"] == 1
    listed = client.get("/api/experiments").json()
    assert listed["total"] == 1 and listed["items"][0]["status_counts"] == {"queued": 6}


def test_experiment_curves_histograms_and_csv(client: TestClient) -> None:
    body = {
        "name": "agg",
        "algorithms": ["RandomPolicy", "SAGG-RIAC"],
        "seeds": [0, 1],
        "settings": SMALL,
    }
    exp = client.post("/api/experiments", json=body).json()
    done = [finish_next(client)["run_id"] for _ in range(3)]  # one SAGG-RIAC run left unfinished
    agg = client.get(f"/api/experiments/{exp['id']}/curves").json()
    assert agg["iterations"] == [0, 10, 20, 30]
    rp, sr = agg["algorithms"]["RandomPolicy"], agg["algorithms"]["SAGG-RIAC"]
    assert rp["runs"] == 2 and sr["runs"] == 1 and rp["run_ids"] == done[:2]
    c0 = client.get(f"/api/runs/{done[0]}/curves").json()
    c1 = client.get(f"/api/runs/{done[1]}/curves").json()
    both = np.array([c0["global"], c1["global"]])
    np.testing.assert_allclose(rp["global"]["mean"], both.mean(0))
    np.testing.assert_allclose(rp["global"]["std"], both.std(0, ddof=1))  # sample std
    assert sr["global"]["std"] == [0.0] * 4  # a single run has no spread
    np.testing.assert_allclose(
        rp["spaces"]["Omega0"]["mean"], np.mean([c0["spaces"]["Omega0"], c1["spaces"]["Omega0"]], 0)
    )
    hist = client.get(f"/api/experiments/{exp['id']}/histograms").json()
    h = hist["algorithms"]["RandomPolicy"]["spaces"]["Omega0"]
    assert h["sizes"] == [1, 2, 3, 4, 5] and sum(h["fraction"]) == pytest.approx(1)
    text = client.get(f"/api/experiments/{exp['id']}/curves.csv").text.splitlines()
    assert text[0].startswith("run_id,algorithm,seed,iteration,arm tip (Omega0),pen (Omega1)")
    assert len(text) == 1 + 3 * 4
    assert client.get(f"/api/runs/{done[0]}/regions").json()["Omega0"][0]["points"] == 30
    assert client.get(f"/api/runs/{done[0]}/analysis").json()["gamma"] == 1.2


def test_upload_twice_and_export_formats(client: TestClient) -> None:
    settings = RunSettings(algorithm="RandomPolicy", seed=3, iterations=20)
    client.post("/api/runs", json={"settings": settings.model_dump(mode="json")})
    a = client.post("/api/worker/claim", json={"protocol": PROTOCOL_VERSION, "worker": "w"}).json()[
        "assignment"
    ]
    url = f"/api/worker/runs/{a['run_id']}/episodes"
    recs = records(settings, 0, 20)
    h = {"X-Lease-Id": a["lease_id"], "Content-Type": "application/octet-stream"}
    b0 = EpisodeBatch.from_records(recs[:12]).to_bytes()
    assert client.put(f"{url}/0", content=b0, headers=h).json() == {
        "seq": 0,
        "stored": True,
        "records": 12,
    }
    assert client.put(f"{url}/0", content=b0, headers=h).json()["stored"] is False
    b1 = EpisodeBatch.from_records(recs[12:]).to_bytes()
    assert client.put(f"{url}/1", content=b1, headers=h).json()["records"] == 20
    r = client.put(f"{url}/2", content=b"garbage", headers=h)
    assert r.status_code == 422 and r.json()["detail"].startswith("body")
    r = client.put(f"{url}/2", content=b1, headers={**h, "X-Lease-Id": "stale"})
    assert r.status_code == 409 and r.json()["code"] == "lease_lost"
    assert client.put(f"{url}/2", content=b1).status_code == 422  # no lease header
    base = f"/api/runs/{a['run_id']}/episodes"
    nd = client.get(base).text.splitlines()
    assert len(nd) == 20 and json.loads(nd[5])["iteration"] == 6
    npz = EpisodeBatch.from_bytes(client.get(base, params={"format": "npz"}).content)
    assert npz.digest() == EpisodeBatch.from_records(recs).digest()
    csv_text = client.get(base, params={"format": "csv"}).text.splitlines()
    assert len(csv_text) == 1 + sum(r.size for r in recs)
    assert client.get(base, params={"format": "xml"}).status_code == 422


def test_cancel_requeue_and_workers_list(client: TestClient) -> None:
    run = client.post(
        "/api/runs", json={"settings": {"algorithm": "IM-PB", "iterations": 5}}
    ).json()
    a = client.post(
        "/api/worker/claim", json={"protocol": PROTOCOL_VERSION, "worker": "wx", "host": "h1"}
    ).json()["assignment"]
    assert client.post(f"/api/runs/{run['id']}/cancel").json()["status"] == "cancelled"
    hb = client.post(f"/api/worker/runs/{run['id']}/heartbeat", json={"lease_id": a["lease_id"]})
    assert hb.json()["cancelled"] is True
    assert client.post(f"/api/runs/{run['id']}/cancel").status_code == 409
    assert client.post(f"/api/runs/{run['id']}/requeue").json()["status"] == "queued"
    workers = client.get("/api/workers").json()
    assert workers[0]["name"] == "wx" and workers[0]["host"] == "h1"


def test_login_link_sets_a_cookie(client: TestClient, db: Database) -> None:
    bare = TestClient(client.app)
    r = bare.get(f"/login?code={create_login_code(db, 600)}", follow_redirects=False)
    assert r.status_code == 303 and "impb_token" in r.headers["set-cookie"]
    assert bare.get("/api/runs").status_code == 200  # the cookie now authenticates
