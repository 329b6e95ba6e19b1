"""The experiment curves are served from a cache that never outlives what it summarises."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from bench.synthetic import run as synthetic_run
from server import aggregate
from server.app import create_app
from server.db.session import Database
from server.settings import Settings
from worker.protocol import PROTOCOL_VERSION, RunSettings

SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


@pytest.fixture
def client(settings: Settings, db: Database, admin_token: str) -> Iterator[TestClient]:
    with TestClient(create_app(settings, db)) as c:
        c.headers["Authorization"] = f"Bearer {admin_token}"
        yield c


def _finish(client: TestClient, scale: float) -> dict[str, Any]:
    """Claim the next run and complete it with its real curves times ``scale``."""
    a = client.post("/api/worker/claim", json={"protocol": PROTOCOL_VERSION, "worker": "w"}).json()
    a = a["assignment"]
    batches: list = []
    out = synthetic_run(RunSettings.model_validate(a["settings"]), on_batch=batches.append)
    for seq, batch in enumerate(batches):
        client.put(
            f"/api/worker/runs/{a['run_id']}/episodes/{seq}",
            content=batch.to_bytes(),
            headers={"X-Lease-Id": a["lease_id"], "Content-Type": "application/octet-stream"},
        ).raise_for_status()
    curves = {
        "iterations": out.curves["iterations"],
        "spaces": {k: [v * scale for v in vs] for k, vs in out.curves["spaces"].items()},
        "global": [v * scale for v in out.curves["global"]],
    }
    client.post(
        f"/api/worker/runs/{a['run_id']}/complete",
        json={
            "lease_id": a["lease_id"],
            "iterations_done": out.iterations_done,
            "seconds": out.seconds,
            "curves": curves,
            "analysis": out.analysis,
            "regions": out.regions,
        },
    ).raise_for_status()
    return curves


def test_each_poll_equals_the_aggregate_computed_afresh(client: TestClient) -> None:
    """Polled between completions (each poll caches its answer), the endpoint answers what the
    aggregate computed from the database at that moment answers."""
    body = {
        "name": "cache",
        "algorithms": ["RandomPolicy", "SAGG-RIAC"],
        "seeds": [0, 1],
        "settings": SMALL,
    }
    exp = client.post("/api/experiments", json=body).json()
    url = f"/api/experiments/{exp['id']}/curves"
    db = client.app.state.db
    assert client.get(url).json()["algorithms"] == {}
    for step in range(4):
        _finish(client, 1.0 + step)
        fresh = json.loads(
            aggregate.experiment_curves(db, exp["id"]).model_dump_json(by_alias=True)
        )
        assert client.get(url).json() == fresh
        assert client.get(url).json() == fresh  # the cached answer
        assert sum(a["runs"] for a in fresh["algorithms"].values()) == step + 1


def test_unknown_experiment_is_404(client: TestClient) -> None:
    r = client.get("/api/experiments/4242/curves")
    assert r.status_code == 404 and "experiment 4242 not found" in r.json()["detail"]
