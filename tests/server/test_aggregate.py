"""The experiment curves are served from a cache that never outlives what it summarises."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import delete

from bench.synthetic import run as synthetic_run
from server.app import create_app
from server.db.engine import make_engine
from server.db.models import RunResult
from server.db.session import Database
from server.settings import Settings
from server.views import aggregate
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


def test_each_poll_equals_the_aggregate_computed_afresh(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Polled between completions (each poll caches its answer), the endpoint answers what the
    aggregate computed from the database at that moment answers: this process's commits alone
    invalidate the cache (no re-check by time here), and deleting runs or the experiment too."""
    monkeypatch.setattr(aggregate, "FRESH_SECONDS", 1e9)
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
    first = client.get(url).json()["algorithms"]["RandomPolicy"]["run_ids"][0]
    assert client.delete(f"/api/runs/{first}").status_code == 204
    fresh = json.loads(aggregate.experiment_curves(db, exp["id"]).model_dump_json(by_alias=True))
    assert client.get(url).json() == fresh and fresh["algorithms"]["RandomPolicy"]["runs"] == 1
    assert client.delete(f"/api/experiments/{exp['id']}").status_code == 204
    assert client.get(url).status_code == 404


def test_another_process_change_is_seen_once_the_answer_is_rechecked(
    client: TestClient, settings: Settings, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run deleted through another connection to the database (as another server process
    would) does not go through this process's commits: the cached answer is checked against
    the database again after ``FRESH_SECONDS`` (0 here: at the next poll)."""
    body = {"name": "other", "algorithms": ["RandomPolicy"], "seeds": [0, 1], "settings": SMALL}
    exp = client.post("/api/experiments", json=body).json()
    url = f"/api/experiments/{exp['id']}/curves"
    _finish(client, 1.0)
    _finish(client, 2.0)
    assert client.get(url).json()["algorithms"]["RandomPolicy"]["runs"] == 2
    monkeypatch.setattr(aggregate, "FRESH_SECONDS", 0.0)
    other = Database(make_engine(settings.database_url))
    try:
        with other.engine.begin() as conn:  # not a Session: no event of this process fires
            conn.execute(delete(RunResult).where(RunResult.run_id == min(exp_run_ids(client, url))))
    finally:
        other.dispose()
    assert client.get(url).json()["algorithms"]["RandomPolicy"]["runs"] == 1


def exp_run_ids(client: TestClient, url: str) -> list[int]:
    return client.get(url).json()["algorithms"]["RandomPolicy"]["run_ids"]


def test_unknown_experiment_is_404(client: TestClient) -> None:
    r = client.get("/api/experiments/4242/curves")
    assert r.status_code == 404 and "experiment 4242 not found" in r.json()["detail"]
