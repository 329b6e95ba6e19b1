"""A run keeps what it ran on: a real ``impb worker`` process completes a run against a live
server, and the API gives back the worker's CPU model and library versions with the run."""

from __future__ import annotations

import os
import subprocess
import sys

import httpx
import pytest

from tests.helpers.live_server import ROOT, LiveServer
from worker.platform_info import collect
from worker.remote.client import WorkerClient

SMALL = {"iterations": 40, "evaluation": {"early": [0, 20], "every": 20, "analysis_goals": 50}}


def _api(live: LiveServer, token: str) -> httpx.Client:
    return httpx.Client(base_url=live.url, headers={"Authorization": f"Bearer {token}"}, timeout=30)


def test_a_completed_run_shows_what_it_ran_on(live_server: LiveServer, admin_token: str) -> None:
    api = _api(live_server, admin_token)
    run = api.post("/api/runs", json={"settings": {"algorithm": "IM-PB", **SMALL}}).json()
    assert run["platform"] is None  # nothing ran it yet
    worker = subprocess.Popen(
        [sys.executable, "-m", "worker.cli", "worker", "--server", live_server.url]
        + ["--max-runs", "1", "--name", "platform-test"],
        cwd=ROOT,
        env={**os.environ, "IMPB_TOKEN": admin_token, "OMP_NUM_THREADS": "1"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        assert worker.wait(timeout=300) == 0
    finally:
        if worker.poll() is None:
            worker.kill()
            worker.wait()
    got = api.get(f"/api/runs/{run['id']}").json()
    assert got["status"] == "succeeded"
    here = collect()  # this process runs on the same machine with the same libraries
    platform = got["platform"]
    assert set(platform) == set(here)
    for key in ("cpu", "cpu_flags", "machine", "python", "package", "numpy", "numba", "scipy"):
        assert platform[key] == here[key], key
    assert platform["cpu"] and platform["openblas"] and platform["numpy"]
    listed = {r["id"]: r for r in api.get("/api/runs").json()["items"]}
    assert listed[run["id"]]["platform"] == platform


@pytest.mark.parametrize(
    ("platform", "field"),
    [({"cpu": "x" * 201}, "cpu"), ({"gpu": "none"}, "gpu"), ({"numpy": 2}, "numpy")],
)
def test_a_bad_platform_record_is_refused_naming_the_field(
    live_server: LiveServer, admin_token: str, platform: dict, field: str
) -> None:
    api = _api(live_server, admin_token)
    run = api.post("/api/runs", json={"settings": {"algorithm": "RandomPolicy", **SMALL}}).json()
    client = WorkerClient(live_server.url, admin_token, "bad-platform")
    a = client.claim()
    assert a is not None and a.run_id == run["id"]
    body = {
        "lease_id": a.lease_id,
        "iterations_done": 0,
        "seconds": 0.0,
        "curves": {"iterations": [], "spaces": {}, "global": []},
        "platform": platform,
    }
    resp = api.post(f"/api/worker/runs/{a.run_id}/complete", json=body)
    assert resp.status_code == 422
    assert any(e["loc"][-1] == field for e in resp.json()["detail"]), resp.json()
    assert api.get(f"/api/runs/{run['id']}").json()["status"] == "running"
