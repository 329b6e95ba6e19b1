"""Tags, notes, rename and delete on experiments and runs, on a live server."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
from sqlalchemy import func, select

from server.db.models import EpisodeChunk, Run, RunResult
from tests.helpers.live_client import claim, client, finish_next

SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


@pytest.fixture
def api(live_server, admin_token: str) -> Iterator[httpx.Client]:
    with client(live_server.url, admin_token) as c:
        yield c


def _exp(api: httpx.Client, seeds: int = 2) -> dict:
    r = api.post(
        "/api/experiments",
        json={
            "name": "labels",
            "algorithms": ["RandomPolicy"],
            "seeds": list(range(seeds)),
            "settings": SMALL,
            "tags": ["draft"],
        },
    )
    assert r.status_code == 201, r.text
    return r.json()


def test_rename_tag_and_annotate(api: httpx.Client) -> None:
    exp = _exp(api)
    assert exp["tags"] == ["draft"]
    r = api.patch(
        f"/api/experiments/{exp['id']}",
        json={"name": "noise, final", "tags": [" paper ", "paper", "gamma"], "notes": "for §4"},
    )
    assert r.status_code == 200, r.text
    got = api.get(f"/api/experiments/{exp['id']}").json()
    assert (got["name"], got["tags"], got["notes"]) == (
        "noise, final",
        ["paper", "gamma"],
        "for §4",
    )
    assert api.get("/api/experiments", params={"q": "§4"}).json()["total"] == 1
    assert api.get("/api/experiments", params={"tag": "gamma"}).json()["total"] == 1
    assert api.get("/api/experiments", params={"tag": "gam"}).json()["total"] == 0
    run = exp["runs"][0]["id"]
    r = api.patch(f"/api/runs/{run}", json={"name": "best one", "notes": "n", "tags": ["x"]})
    assert r.status_code == 200 and r.json()["name"] == "best one"
    r = api.patch(f"/api/runs/{run}", json={"notes": "only notes"})
    assert r.json()["name"] == "best one" and r.json()["tags"] == ["x"]  # the rest kept
    assert api.patch(f"/api/runs/{run}", json={"name": None}).json()["name"] is None
    for bad in (
        {"tags": ["a" * 65]},
        {"name": ""},
        {"tags": "x"},
        {"colour": 1},
        {"notes": "a\x00"},
        {"tags": ["\x00"]},
    ):
        assert api.patch(f"/api/runs/{run}", json=bad).status_code == 422, bad
    bad = api.patch(f"/api/experiments/{exp['id']}", json={"name": None})
    assert bad.status_code == 422 and "name" in bad.json()["detail"]
    assert api.patch("/api/runs/999999", json={"notes": ""}).status_code == 404


def test_delete_refuses_running_and_removes_the_log(api: httpx.Client, live_server) -> None:
    exp = _exp(api, seeds=3)
    done = finish_next(api)["run_id"]
    db = live_server.db
    with db.transaction(write=False) as s:
        assert s.scalar(select(func.count()).where(EpisodeChunk.run_id == done)) > 0
    running = claim(api)["run_id"]
    r = api.delete(f"/api/runs/{running}")
    assert r.status_code == 409 and "cancel it first" in r.json()["detail"]
    r = api.delete(f"/api/experiments/{exp['id']}")
    assert r.status_code == 409 and "1 running run" in r.json()["detail"]
    assert api.get("/api/runs", params={"experiment_id": exp["id"]}).json()["total"] == 3
    assert api.delete(f"/api/runs/{done}").status_code == 204
    assert api.get(f"/api/runs/{done}").status_code == 404
    assert api.delete(f"/api/runs/{done}").status_code == 404
    with db.transaction(write=False) as s:
        assert s.scalar(select(func.count()).where(EpisodeChunk.run_id == done)) == 0
        assert s.get(RunResult, done) is None
    assert api.post(f"/api/runs/{running}/cancel").status_code == 200
    assert api.delete(f"/api/experiments/{exp['id']}").status_code == 204
    assert api.get(f"/api/experiments/{exp['id']}").status_code == 404
    with db.transaction(write=False) as s:
        assert s.scalar(select(func.count()).select_from(Run)) == 0


def test_worker_tokens_cannot_edit_or_delete(api: httpx.Client, live_server, worker_token) -> None:
    exp = _exp(api)
    with client(live_server.url, worker_token) as w:
        assert w.patch(f"/api/runs/{exp['runs'][0]['id']}", json={"notes": "x"}).status_code == 403
        assert w.delete(f"/api/experiments/{exp['id']}").status_code == 403
