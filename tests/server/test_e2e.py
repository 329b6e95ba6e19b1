"""End to end: a real uvicorn server on a loopback port and real ``impb worker`` processes."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest

from server.db.session import Database
from server.settings import Settings
from tests.helpers.live_server import ROOT, LiveServer, start_server
from tests.helpers.procs import HEALTHY_LEASE_S, STARTUP_S
from tests.helpers.worker_with import SYNTHETIC, impb_command
from worker.protocol import EpisodeBatch
from worker.remote.client import WorkerClient
from worker.settings import RunSettings

ALGORITHMS = ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"]
SMALL = {
    "iterations": 150,
    "evaluation": {"early": [0, 10, 50, 100], "every": 50, "analysis_goals": 200},
}


def _api(live: LiveServer, token: str) -> httpx.Client:
    return httpx.Client(base_url=live.url, headers={"Authorization": f"Bearer {token}"}, timeout=30)


def _worker(
    live: LiveServer,
    token: str,
    *extra: str,
    env: dict[str, str] | None = None,
    log: Path | None = None,
    run_fn: str | None = None,
) -> subprocess.Popen[bytes]:
    out = open(log, "wb") if log else subprocess.DEVNULL  # noqa: SIM115 - closed with the process
    return subprocess.Popen(
        [*impb_command(run_fn), "worker", "--server", live.url, *extra],
        cwd=ROOT,
        env={**os.environ, "IMPB_TOKEN": token, "OMP_NUM_THREADS": "1", **(env or {})},
        stdout=out,
        stderr=subprocess.STDOUT,
    )


def _wait(cond: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def _run(api: httpx.Client, run_id: int) -> dict:
    return api.get(f"/api/runs/{run_id}").json()


@pytest.fixture
def procs() -> Iterator[list[subprocess.Popen[bytes]]]:
    started: list[subprocess.Popen[bytes]] = []
    yield started
    for p in started:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)


def test_sweep_runs_to_completion_and_matches_direct_runs(
    live_server: LiveServer, admin_token: str, procs: list, tmp_path: Path
) -> None:
    from worker import runner

    direct: dict[tuple[str, int], tuple[dict, str]] = {}
    for algorithm in ALGORITHMS:
        for seed in (0, 1):
            batches: list[EpisodeBatch] = []
            out = runner.run(
                RunSettings(algorithm=algorithm, seed=seed, **SMALL), on_batch=batches.append
            )
            direct[algorithm, seed] = (out.curves, EpisodeBatch.concatenate(batches).digest())

    api = _api(live_server, admin_token)
    exp = api.post(
        "/api/experiments",
        json={"name": "e2e", "algorithms": ALGORITHMS, "seeds": [0, 1], "settings": SMALL},
    ).json()
    for i in range(2):
        procs.append(
            _worker(
                live_server,
                admin_token,
                "--idle-exit",
                "2",
                "--batch-size",
                "40",
                log=tmp_path / f"worker{i}.log",
            )
        )

    def finished() -> bool:
        counts = api.get(f"/api/experiments/{exp['id']}").json()["status_counts"]
        assert not set(counts) - {"queued", "running", "succeeded"}, counts
        if counts.get("succeeded") == 8:
            return True
        if all(p.poll() is not None for p in procs):
            raise AssertionError(f"every worker exited before the sweep ended: {counts}")
        return False

    try:
        _wait(finished, 90, "the sweep")
    except AssertionError:  # show what the workers said
        for log in sorted(tmp_path.glob("worker*.log")):
            print(log.name, log.read_text()[-3000:])
        raise
    for run in exp["runs"]:
        curves = api.get(f"/api/runs/{run['id']}/curves").json()
        expected_curves, expected_digest = direct[run["algorithm"], run["seed"]]
        assert curves == expected_curves, run
        npz = api.get(f"/api/runs/{run['id']}/episodes", params={"format": "npz"}).content
        assert EpisodeBatch.from_bytes(npz).digest() == expected_digest
    agg = api.get(f"/api/experiments/{exp['id']}/curves").json()
    assert set(agg["algorithms"]) == set(ALGORITHMS)
    assert all(a["runs"] == 2 for a in agg["algorithms"].values())
    workers = api.get("/api/workers").json()
    assert sum(w["runs_done"] for w in workers) == 8
    for p in procs:
        assert p.wait(timeout=30) == 0


def test_workers_racing_for_one_run(live_server: LiveServer, admin_token: str) -> None:
    api = _api(live_server, admin_token)
    run = api.post("/api/runs", json={"settings": {"algorithm": "IM-PB"}}).json()
    clients = [WorkerClient(live_server.url, admin_token, f"racer{i}") for i in range(8)]
    barrier = threading.Barrier(len(clients))
    got: list[object] = [None] * len(clients)

    def race(i: int) -> None:
        barrier.wait()
        got[i] = clients[i].claim()

    threads = [threading.Thread(target=race, args=(i,)) for i in range(len(clients))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    winners = [g for g in got if g is not None]
    assert len(winners) == 1 and winners[0].run_id == run["id"]  # type: ignore[attr-defined]
    assert _run(api, run["id"])["attempts"] == 1
    for c in clients:
        c.close()


SYNTH = ("--batch-size", "20")  # with run_fn=SYNTHETIC: random policies, optionally slowed


def test_lease_expires_when_a_worker_dies(
    settings: Settings, db: Database, admin_token: str, procs: list
) -> None:
    live, server, thread = start_server(
        settings.model_copy(update={"lease_seconds": HEALTHY_LEASE_S, "reap_interval": 0.2}), db
    )
    try:
        api = _api(live, admin_token)
        run = api.post(
            "/api/runs", json={"settings": {"algorithm": "RandomPolicy", "iterations": 60}}
        ).json()
        slow = _worker(
            live, admin_token, *SYNTH, env={"IMPB_SYNTHETIC_DELAY": "0.5"}, run_fn=SYNTHETIC
        )
        procs.append(slow)
        _wait(lambda: _run(api, run["id"])["status"] == "running", STARTUP_S, "the claim")
        slow.send_signal(signal.SIGKILL)
        slow.wait()
        _wait(lambda: _run(api, run["id"])["status"] == "queued", 60, "the lease to expire")
        assert "lost its lease" in _run(api, run["id"])["error"]
        procs.append(_worker(live, admin_token, *SYNTH, "--max-runs", "1", run_fn=SYNTHETIC))
        _wait(lambda: _run(api, run["id"])["status"] == "succeeded", 30, "the second attempt")
        final = _run(api, run["id"])
        assert final["attempts"] == 2 and final["records"] == 60 and final["error"] is None
    finally:
        server.should_exit = True  # type: ignore[attr-defined]
        thread.join(timeout=10)


def test_cancelled_run_stops_its_worker_and_sigterm_gives_runs_back(
    settings: Settings, db: Database, admin_token: str, procs: list
) -> None:
    live, server, thread = start_server(
        settings.model_copy(update={"lease_seconds": HEALTHY_LEASE_S}), db
    )
    try:
        api = _api(live, admin_token)
        body = {"settings": {"algorithm": "RandomPolicy", "iterations": 400}}
        first, second = (api.post("/api/runs", json=body).json() for _ in range(2))
        worker = _worker(
            live, admin_token, *SYNTH, env={"IMPB_SYNTHETIC_DELAY": "0.02"}, run_fn=SYNTHETIC
        )
        procs.append(worker)
        _wait(lambda: _run(api, first["id"])["records"] > 0, STARTUP_S, "uploads")
        assert api.post(f"/api/runs/{first['id']}/cancel").json()["status"] == "cancelled"
        # The worker learns it at its next heartbeat, drops the run and claims the next one.
        _wait(lambda: _run(api, second["id"])["status"] == "running", 60, "the next claim")
        assert _run(api, first["id"])["status"] == "cancelled"
        worker.send_signal(signal.SIGTERM)
        assert worker.wait(timeout=20) == 0
        after = _run(api, second["id"])
        assert after["status"] == "queued" and after["attempts"] == 0 and after["worker"] is None
    finally:
        server.should_exit = True  # type: ignore[attr-defined]
        thread.join(timeout=10)
