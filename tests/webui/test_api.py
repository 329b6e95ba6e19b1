"""The dashboard's pages and JSON endpoints in-process (FastAPI's TestClient, a SQLite file)."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.app import create_app, open_database
from server.settings import Settings
from server.stores.auth import create_login_code, create_token
from tests.helpers.episode_logs import random_log
from worker.protocol import PROTOCOL_VERSION
from worker.settings import EvaluationConfig
from worker.world import World
from worker.world.config import WorldConfig
from worker.world.spaces import SPACE_NAMES

HTML_NAME = '<script>alert("x")</script><b>bold</b>'


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    token = create_token(db, "test", "admin")
    with TestClient(create_app(settings, db)) as c:
        c.headers["Authorization"] = f"Bearer {token}"
        yield c
    db.dispose()


def stored_run(client: TestClient, records: int = 200) -> dict[str, Any]:
    """A run whose episode log (random policies in the real world) is stored and completed."""
    exp = client.post(
        "/api/experiments",
        json={
            "name": HTML_NAME,
            "algorithms": ["IM-PB"],
            "seeds": [0],
            "settings": {"iterations": records},
        },
    ).json()
    run_id = exp["runs"][0]["id"]
    got = client.post(
        "/api/worker/claim", json={"protocol": PROTOCOL_VERSION, "worker": "w"}
    ).json()["assignment"]
    assert got["run_id"] == run_id
    lease = got["lease_id"]
    log = random_log(records)
    log = dataclasses.replace(log, iteration=log.iteration + 1)  # a run's log counts from 1
    schedule = EvaluationConfig().schedule(records)
    r = client.put(
        f"/api/worker/runs/{run_id}/episodes/0",
        content=log.to_bytes(),
        headers={"x-lease-id": lease, "content-type": "application/octet-stream"},
    )
    assert r.status_code == 200, r.text
    regions = {"Omega0": [{"lo": [-1, -1, -0.2], "hi": [1, 1, 1], "points": 3,
                           "interest": {"policy": 0.1, "procedure": 0.2}}]}  # fmt: skip
    r = client.post(
        f"/api/worker/runs/{run_id}/complete",
        json={
            "lease_id": lease,
            "iterations_done": records,
            "seconds": 1.0,
            "curves": {
                "iterations": schedule,
                "spaces": {name: [1.0] * len(schedule) for name in SPACE_NAMES},
                "global": [1.0] * len(schedule),
            },
            "regions": regions,
        },
    )
    assert r.status_code == 200, r.text
    return {"id": run_id, "experiment_id": exp["id"], "log": log}


def test_pages_render_as_shells(client: TestClient) -> None:
    exp = client.post(
        "/api/experiments", json={"name": "shell", "algorithms": ["IM-PB"], "seeds": [0]}
    ).json()
    run_id = exp["runs"][0]["id"]
    for path in ("/", "/runs", "/launch", f"/experiments/{exp['id']}", f"/runs/{run_id}"):
        r = client.get(path)
        assert r.status_code == 200, path
        assert r.headers["content-type"].startswith("text/html")
        assert "/static/vendor/uplot/uPlot.iife.min.js" in r.text
    # An unknown run or experiment is a 404 page, not an empty shell.
    for path in ("/experiments/999", "/runs/999", "/runs/abc"):
        r = client.get(path)
        assert r.status_code == 404, path
        assert r.headers["content-type"].startswith("text/html")
    assert client.get("/static/vendor/uplot/uPlot.iife.min.js").status_code == 200
    assert "MIT" in client.get("/static/vendor/uplot/LICENSE").text


def test_launch_form_shows_the_code_defaults(client: TestClient) -> None:
    html = client.get("/launch").text
    assert 'data-path="settings.learner.gamma"' in html
    assert 'value="1.2"' in html  # LearnerConfig.gamma's default
    assert 'data-path="settings.evaluation.analysis_goals"' in html
    for algo in ("RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"):
        assert f'value="{algo}"' in html
    schema = client.get("/api/ui/settings-schema").json()
    names = [f["name"] for g in schema["groups"] for f in g["fields"]]
    assert "settings.iterations" in names and "settings.world.floor" in names


def test_login_link_sets_the_cookie(client: TestClient) -> None:
    client.headers.pop("Authorization")
    assert client.get("/api/runs").status_code == 401
    code = create_login_code(client.app.state.db, 600)  # type: ignore[attr-defined]
    r = client.get(f"/login?code={code}", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/"
    assert "httponly" in r.headers["set-cookie"].lower()
    assert client.get("/api/runs").status_code == 200


def test_dashboard_endpoints_need_a_token(client: TestClient) -> None:
    client.headers.pop("Authorization")
    assert client.get("/api/runs/1/choices").status_code == 401
    assert (
        client.post("/api/runs/1/reach", json={"space": "Omega0", "goal": [0]}).status_code == 401
    )


def test_choices_and_scatter(client: TestClient) -> None:
    run = stored_run(client)
    c = client.get(f"/api/runs/{run['id']}/choices", params={"window": 50}).json()
    assert c["starts"] == [1, 51, 101, 151]
    assert set(c["strategies"]) == {"random", "policy", "procedure"}
    default = client.get(f"/api/runs/{run['id']}/choices").json()
    assert default["window"] == 8  # about 25 windows
    s = client.get(f"/api/runs/{run['id']}/scatter", params={"space": "Omega0", "x": 0, "y": 2})
    body = s.json()
    assert body["total"] == int(run["log"].sizes.sum())
    assert 0 < body["shown"] <= body["total"]
    assert client.get(f"/api/runs/{run['id']}/scatter", params={"space": "Nope"}).status_code == 422
    r = client.get(f"/api/runs/{run['id']}/scatter", params={"space": "Omega5", "x": 0, "y": 2})
    assert r.status_code == 422 and "component" in r.json()["detail"]


def test_reach_returns_the_policy_its_stored_outcomes_and_the_world(client: TestClient) -> None:
    """Stored data only: the entry's policy and outcomes, and the world settings its view
    replays it with (here, the world itself, executing that policy in the test process)."""
    run = stored_run(client)
    r = client.post(
        f"/api/runs/{run['id']}/reach", json={"space": "Omega0", "goal": [0.3, 0.3, None]}
    )
    assert r.status_code == 200, r.text
    body = r.json()
    size = body["entry"]["size"]
    assert len(body["policy"]) == size
    assert "trajectory" not in body and body["world_name"] == "arm"
    assert body["world"] == WorldConfig().model_dump(mode="json")
    execution = World(WorldConfig(**body["world"])).execute(body["policy"], trajectory=True)
    stored = np.array([[np.nan if v is None else v for v in row] for row in body["outcomes"]])
    np.testing.assert_array_equal(stored, execution.outcomes)  # the records, as stored
    assert execution.trajectory is not None
    traj = execution.trajectory.to_dict()
    assert len(traj["tip"]) == size * traj["steps_per_primitive"]
    assert body["reached"] == pytest.approx(traj["tip"][-1])
    assert body["reached"] == pytest.approx(body["entry"]["outcome"])
    for key in ("angles", "pen", "drawing", "line", "joystick1", "joystick2", "character", "hand"):
        assert len(traj[key]) == len(traj["tip"])
    bad = client.post(
        f"/api/runs/{run['id']}/reach", json={"space": "Omega0", "goal": [1, 2, 3, 4]}
    )
    assert bad.status_code == 422


def test_reach_before_any_episode_is_404(client: TestClient) -> None:
    run = client.post("/api/runs", json={"settings": {"algorithm": "IM-PB"}}).json()
    r = client.post(f"/api/runs/{run['id']}/reach", json={"space": "Omega0", "goal": [0, 0, 0]})
    assert r.status_code == 404
    assert client.get("/api/runs/999/choices").status_code == 404


def test_endpoints_answer_on_a_long_log(client: TestClient) -> None:
    """A 25,000-iteration log: thinned scatter, windowed choices, a reach (timed in bench/)."""
    run = stored_run(client, records=200)
    big = random_log(2000, seed=1)
    from webui import episodes

    # Tile the 2,000 records into 26,000 (the server's parsing is tested elsewhere).
    reps = 13
    tiled = type(big)(*(np.concatenate([getattr(big, f)] * reps) for f in big.FIELDS))
    client.app.state.db.cache_of(episodes.LOGS).put(run["id"], (200, tiled))  # seeding it
    r = client.get(f"/api/runs/{run['id']}/scatter", params={"space": "Omega0"})
    assert r.status_code == 200
    assert 0 < r.json()["shown"] == len(r.json()["points"]["x"]) <= 5000 < r.json()["total"]
    r = client.get(f"/api/runs/{run['id']}/choices")
    assert r.status_code == 200
    r = client.post(
        f"/api/runs/{run['id']}/reach", json={"space": "Omega1", "goal": [0, 0.5, None]}
    )
    assert r.status_code == 200
