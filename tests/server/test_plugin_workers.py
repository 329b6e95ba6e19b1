"""Real ``impb worker`` processes whose installations differ: one lacking a learner, one with
another version of it, one like the server's. Each claims only what it has; the run neither of
the first two can take stays queued and says why, in the API and on its page (a real uvicorn
server, HTML and scripts over HTTP)."""

from __future__ import annotations

import os
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.helpers.live_server import ROOT, LiveServer
from tests.helpers.procs import STARTUP_S, wait_for
from tests.helpers.worker_plugins import command
from tests.helpers.worker_with import SYNTHETIC

SMALL = {"iterations": 40, "evaluation": {"early": [0, 10], "every": 20, "analysis_goals": 50}}


@pytest.fixture
def started(tmp_path: Path) -> Iterator[list[subprocess.Popen[bytes]]]:
    procs: list[subprocess.Popen[bytes]] = []
    yield procs
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)


def _worker(
    live: LiveServer, token: str, name: str, spec: dict[str, Any], log: Path
) -> subprocess.Popen[bytes]:
    with log.open("wb") as out:
        return subprocess.Popen(
            [
                *command(spec, SYNTHETIC),
                "worker",
                "--server",
                live.url,
                "--name",
                name,
                "--batch-size",
                "20",
                "--idle-exit",
                "300",
            ],
            cwd=ROOT,
            env={**os.environ, "IMPB_TOKEN": token, "OMP_NUM_THREADS": "1"},
            stdout=out,
            stderr=subprocess.STDOUT,
        )


def _seen(api: httpx.Client, name: str) -> dict[str, Any] | None:
    workers = api.get("/api/workers").json()
    return next((w for w in workers if w["name"] == name), None)


def test_workers_claim_only_what_they_have_and_the_run_left_says_why(
    live_server: LiveServer,
    admin_token: str,
    worker_token: str,
    started: list[subprocess.Popen[bytes]],
    tmp_path: Path,
) -> None:
    api = httpx.Client(
        base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"}, timeout=30
    )

    def create(algorithm: str) -> int:
        body = {"settings": {"algorithm": algorithm, **SMALL}}
        got = api.post("/api/runs", json=body)
        got.raise_for_status()
        return int(got.json()["id"])

    def run(run_id: int) -> dict[str, Any]:
        return dict(api.get(f"/api/runs/{run_id}").json())

    impb = create("IM-PB")  # the oldest: a worker that could take it would take it first
    other = create("RandomPolicy")
    logs = {n: tmp_path / f"{n}.log" for n in ("no-impb", "newer", "full")}
    started.append(
        _worker(live_server, worker_token, "no-impb", {"without": ["IM-PB"]}, logs["no-impb"])
    )
    wait_for(
        lambda: run(other)["status"] == "succeeded",
        STARTUP_S,
        f"the worker lacking IM-PB to run RandomPolicy run {other}: {logs['no-impb'].read_text()}",
    )
    assert run(other)["worker"] == "no-impb"
    got = run(impb)
    assert (got["status"], got["attempts"], got["worker"]) == ("queued", 0, None)
    assert got["waiting_reason"] == "no connected worker has learner IM-PB at 1.0"
    assert got["plugins"]["learner"] == {"name": "IM-PB", "version": "1.0"}
    seen = _seen(api, "no-impb")
    assert seen is not None and "IM-PB" not in seen["plugins"]["learners"]
    assert seen["plugins"]["learners"]["RandomPolicy"] == "1.0"

    started.append(
        _worker(live_server, worker_token, "newer", {"versions": {"IM-PB": "2.0"}}, logs["newer"])
    )
    wait_for(lambda: _seen(api, "newer"), STARTUP_S, "the worker with IM-PB 2.0 to claim")
    wait_for(
        lambda: "(connected: 2.0)" in (run(impb)["waiting_reason"] or ""),
        30,
        "the waiting reason to name the connected version",
    )
    got = run(impb)
    assert got["waiting_reason"] == "no connected worker has learner IM-PB at 1.0 (connected: 2.0)"
    assert (got["status"], got["attempts"]) == ("queued", 0)
    listed = api.get("/api/runs", params={"status": "queued"}).json()["items"]
    assert [r["waiting_reason"] for r in listed if r["id"] == impb] == [got["waiting_reason"]]

    # The run's page shows it: the line the page's script fills from waiting_reason.
    page = api.get(f"/runs/{impb}")
    assert page.status_code == 200 and 'id="run-waiting"' in page.text
    script = api.get("/static/js/run.js").text
    assert "r.waiting_reason" in script and '"run-waiting"' in script

    started.append(_worker(live_server, worker_token, "full", {}, logs["full"]))
    wait_for(
        lambda: run(impb)["status"] == "succeeded",
        STARTUP_S,
        f"the worker like the server's to run IM-PB run {impb}: {logs['full'].read_text()}",
    )
    got = run(impb)
    assert (got["worker"], got["waiting_reason"]) == ("full", None)
    assert got["cpu"]  # the claiming worker's CPU model, recorded on the run
    episodes = api.get(f"/api/runs/{impb}/episodes", params={"format": "csv"})
    assert episodes.headers["x-impb-world"] == "arm 1.0"
    assert episodes.headers["x-impb-learner"] == "IM-PB 1.0"
    assert f"run {other}: claimed" in logs["no-impb"].read_text()
    for name in ("no-impb", "newer"):
        assert f"run {impb}: claimed" not in logs[name].read_text()
    assert f"run {impb}: claimed" in logs["full"].read_text()
