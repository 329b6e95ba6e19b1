"""Ids are never handed out twice: after the newest run and the newest experiment are deleted
(and the server restarted on the same database), new runs and experiments get ids above every id
ever handed out, so a bookmark, a compare link or an export naming a deleted one never names
another. On a real uvicorn server, SQLite file and PostgreSQL."""

from __future__ import annotations

import httpx
import pytest

from server.app import open_database
from server.settings import Settings
from server.stores.auth import create_token
from tests.helpers.live_client import client
from tests.helpers.live_server import start_server

SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


def _experiment(api: httpx.Client, seeds: int) -> tuple[int, list[int]]:
    r = api.post(
        "/api/experiments",
        json={
            "name": "ids",
            "algorithms": ["RandomPolicy"],
            "seeds": list(range(seeds)),
            "settings": SMALL,
        },
    )
    assert r.status_code == 201, r.text
    return r.json()["id"], [run["id"] for run in r.json()["runs"]]


def _run(api: httpx.Client) -> int:
    r = api.post("/api/runs", json={"settings": {"algorithm": "RandomPolicy", **SMALL}})
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


@pytest.mark.parametrize("restart", [False, True], ids=["same-server", "restarted"])
def test_deleted_ids_are_never_handed_out_again(settings: Settings, restart: bool) -> None:
    db = open_database(settings)
    token = create_token(db, "ids-admin", "admin")
    live, server, thread = start_server(settings, db)
    try:
        with client(live.url, token) as api:
            first_exp, first_runs = _experiment(api, seeds=2)
            last_exp, last_exp_runs = _experiment(api, seeds=2)
            last_run = _run(api)
            handed_out_runs = [*first_runs, *last_exp_runs, last_run]
            assert last_run == max(handed_out_runs) and last_exp > first_exp
            assert api.delete(f"/api/runs/{last_run}").status_code == 204
            assert api.delete(f"/api/experiments/{last_exp}").status_code == 204
            # What is left: the first experiment and its runs, all below the deleted ids.
            assert api.get("/api/runs").json()["total"] == len(first_runs)
        if restart:
            server.should_exit = True  # type: ignore[attr-defined]
            thread.join(timeout=10)
            db.dispose()
            db = open_database(settings)
            live, server, thread = start_server(settings, db)
        with client(live.url, token) as api:
            new_exp, new_exp_runs = _experiment(api, seeds=2)
            new_run = _run(api)
            assert new_exp > last_exp, (new_exp, last_exp)
            assert min([*new_exp_runs, new_run]) > max(handed_out_runs), (
                new_exp_runs,
                new_run,
                handed_out_runs,
            )
            # The deleted ids still name nothing.
            assert api.get(f"/api/runs/{last_run}").status_code == 404
            for run_id in last_exp_runs:
                assert api.get(f"/api/runs/{run_id}").status_code == 404
            assert api.get(f"/api/experiments/{last_exp}").status_code == 404
    finally:
        server.should_exit = True  # type: ignore[attr-defined]
        thread.join(timeout=10)
        db.dispose()
