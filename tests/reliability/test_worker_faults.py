"""Workers that die, freeze, or cannot upload: real uvicorn and ``impb worker`` processes.

- A worker SIGKILLed in mid-run: its run goes back to the queue when the lease ends, another
  worker finishes it, and what is stored equals an uninterrupted ``worker.runner.run`` (the real
  learners) with the same seed, each record once.
- A worker paused (SIGSTOP) past its lease and resumed (SIGCONT): it drops the run and never
  writes into the new attempt.
"""

from __future__ import annotations

import signal

from bench.synthetic import run as synthetic_run
from tests.helpers.procs import HEALTHY_LEASE_S, SMALL_EVAL, Procs, run_of, wait_for
from tests.helpers.run_results import expected, stored
from tests.helpers.worker_with import SLOW_RUNNER, SYNTHETIC
from worker.settings import RunSettings


def test_sigkilled_worker_run_is_finished_by_another_identically(procs: Procs) -> None:
    settings = RunSettings(algorithm="IM-PB", seed=3, iterations=300, evaluation=SMALL_EVAL)
    want_curves, want_digest = expected(settings)
    srv = procs.server(IMPB_LEASE_SECONDS=HEALTHY_LEASE_S, IMPB_REAP_INTERVAL=0.2)
    api = srv.api()
    run_id = api.post("/api/runs", json={"settings": settings.model_dump(mode="json")}).json()["id"]

    # Worker A runs the real learners, slowed after each 25-record batch, and dies mid-run.
    a = procs.worker(
        srv.url,
        srv.token,
        "victim",
        "--batch-size",
        "25",
        env={"IMPB_TEST_BATCH_DELAY": "0.4"},
        run_fn=SLOW_RUNNER,
    )
    wait_for(lambda: run_of(api, run_id)["records"] >= 50, 60, "worker A's first uploads")
    a.send_signal(signal.SIGKILL)
    a.wait(timeout=10)
    killed_at = run_of(api, run_id)
    assert killed_at["status"] == "running" and 0 < killed_at["records"] < 300, killed_at

    # No heartbeat: the lease ends and the run is queued again, its attempt counted.
    wait_for(lambda: run_of(api, run_id)["status"] == "queued", 30, "the lease to expire")
    assert "lost its lease" in run_of(api, run_id)["error"]

    # Worker B (the plain runner, another batch size) takes it from the start and finishes it.
    b = procs.worker(srv.url, srv.token, "rescuer", "--batch-size", "40", "--max-runs", "1")
    wait_for(lambda: run_of(api, run_id)["status"] == "succeeded", 90, "worker B to finish")
    assert b.wait(timeout=30) == 0
    final = run_of(api, run_id)
    assert final["attempts"] == 2 and final["worker"] == "rescuer"
    assert final["records"] == 300
    curves, digest, iterations = stored(api, run_id)
    assert curves == want_curves
    assert digest == want_digest
    assert len(iterations) == 300 == len(set(iterations))  # nothing stored twice
    assert iterations == sorted(iterations)


def test_paused_worker_past_its_lease_never_overwrites_the_new_attempt(procs: Procs) -> None:
    settings = RunSettings(algorithm="RandomPolicy", seed=11, iterations=200)
    want_curves, want_digest = expected(settings, synthetic_run)
    srv = procs.server(IMPB_LEASE_SECONDS=HEALTHY_LEASE_S, IMPB_REAP_INTERVAL=0.2)
    api = srv.api()
    run_id = api.post(
        "/api/runs", json={"settings": {"algorithm": "RandomPolicy", "seed": 11, "iterations": 200}}
    ).json()["id"]
    slow = {"IMPB_SYNTHETIC_DELAY": "0.02"}  # 200 iterations: about 4 s of work
    a = procs.worker(
        srv.url, srv.token, "sleeper", "--batch-size", "20", env=slow, run_fn=SYNTHETIC
    )
    wait_for(lambda: run_of(api, run_id)["records"] >= 40, 30, "worker A's uploads")
    a.send_signal(signal.SIGSTOP)
    wait_for(lambda: run_of(api, run_id)["status"] == "queued", 30, "A's lease to expire")

    b = procs.worker(
        srv.url, srv.token, "successor", "--batch-size", "20", env=slow, run_fn=SYNTHETIC
    )
    wait_for(
        lambda: (r := run_of(api, run_id))["worker"] == "successor" and r["records"] >= 20,
        30,
        "B's attempt to upload",
    )
    a.send_signal(signal.SIGCONT)  # A wakes up holding batches for a lease that is gone
    wait_for(lambda: "lease lost" in procs.worker_log("sleeper"), 30, "A to notice")
    wait_for(lambda: run_of(api, run_id)["status"] == "succeeded", 60, "B to finish")

    final = run_of(api, run_id)
    assert final["worker"] == "successor" and final["attempts"] == 2
    assert final["records"] == 200
    curves, digest, iterations = stored(api, run_id)
    assert curves == want_curves and digest == want_digest
    assert len(iterations) == 200 == len(set(iterations)) and iterations == sorted(iterations)
    workers = {w["name"]: w for w in api.get("/api/workers").json()}
    assert workers["sleeper"]["runs_done"] == 0 and workers["successor"]["runs_done"] == 1
    assert a.poll() is None and b.poll() is None  # both alive, back to polling the queue
