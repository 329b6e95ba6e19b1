"""Runs resumed from their checkpoints by other workers, through a real loopback server.

A run is executed by a worker process that kills itself (real SIGKILL) at a fixed iteration; its
lease expires, another worker process claims it, downloads the checkpoint, the log the server
kept and the run's state, restores the state and goes on, until it too is killed; after three
such deaths a last worker finishes the run. What the server then holds (episode log, curves,
analysis, regions) equals an uninterrupted run of the same settings, bit for bit, for each of
the four algorithms.
"""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys

import httpx
import pytest

from server.settings import DB_FILENAME
from tests.helpers.procs import (
    HEALTHY_LEASE_S,
    ROOT,
    SMALL_EVAL,
    Procs,
    ServerProc,
    run_of,
    wait_for,
)
from tests.helpers.run_results import stored
from worker import runner
from worker.learners.declarations import ALGORITHMS
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings

ITERATIONS = 150
EVERY = 25
KILLS = (40, 80, 110)  # resumed from 25, 75 and 100
EXACT = ("--checkpoint-cost-factor", "0")  # a checkpoint at every --checkpoint-every


def killing_worker(procs: Procs, url: str, token: str, name: str, at: int) -> subprocess.Popen:
    out = open(procs.tmp / f"{name}.log", "ab")  # noqa: SIM115 - the process owns it
    proc = subprocess.Popen(
        [sys.executable, "-m", "tests.helpers.kill_at", str(at), "worker", "--server", url,
         "--name", name, "--checkpoint-every", str(EVERY), *EXACT, "--batch-size", "10"],
        cwd=ROOT,
        env={"PATH": "/usr/bin:/bin", "IMPB_TOKEN": token, "OMP_NUM_THREADS": "1"},
        stdout=out,
        stderr=subprocess.STDOUT,
    )  # fmt: skip
    out.close()
    procs.started.append(proc)
    return proc


def killed_past_its_checkpoint(
    procs: Procs, settings: RunSettings
) -> tuple[ServerProc, httpx.Client, int]:
    """A server and its API, and a run of ``settings`` on it whose worker was killed at
    iteration 60, after its checkpoint at 50: the run is queued again, to be resumed."""
    srv = procs.server(
        IMPB_LEASE_SECONDS=HEALTHY_LEASE_S, IMPB_REAP_INTERVAL=0.2, IMPB_MAX_ATTEMPTS=10
    )
    api = srv.api()
    run_id = api.post("/api/runs", json={"settings": settings.model_dump(mode="json")}).json()["id"]
    w = killing_worker(procs, srv.url, srv.token, "w0", 60)
    assert w.wait(timeout=120) == -9, procs.worker_log("w0")
    wait_for(lambda: run_of(api, run_id)["status"] == "queued", 60, "the lease to expire")
    return srv, api, int(run_id)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_killed_three_times_and_resumed_by_other_workers_is_the_uninterrupted_run(
    algorithm: str, procs: Procs
) -> None:
    settings = RunSettings(
        algorithm=algorithm, seed=2, iterations=ITERATIONS, evaluation=SMALL_EVAL
    )
    batches: list[EpisodeBatch] = []
    want = runner.run(settings, on_batch=batches.append)
    want_digest = EpisodeBatch.concatenate(batches).digest()

    # Each death is a lost lease, which counts as an attempt: allow more than the default.
    srv = procs.server(
        IMPB_LEASE_SECONDS=HEALTHY_LEASE_S, IMPB_REAP_INTERVAL=0.2, IMPB_MAX_ATTEMPTS=10
    )
    api = srv.api()
    run_id = api.post("/api/runs", json={"settings": settings.model_dump(mode="json")}).json()["id"]
    for k, at in enumerate(KILLS):
        w = killing_worker(procs, srv.url, srv.token, f"w{k}", at)
        assert w.wait(timeout=120) == -9, procs.worker_log(f"w{k}")
        wait_for(lambda: run_of(api, run_id)["status"] == "queued", 60, "the lease to expire")
    last = procs.worker(
        srv.url, srv.token, "finisher", "--checkpoint-every", str(EVERY), *EXACT, "--max-runs", "1"
    )
    wait_for(lambda: run_of(api, run_id)["status"] == "succeeded", 120, "the last worker")
    assert last.wait(timeout=30) == 0

    curves, digest, iterations = stored(api, run_id)
    assert digest == want_digest
    assert curves == want.curves
    assert api.get(f"/api/runs/{run_id}/analysis").json() == json.loads(json.dumps(want.analysis))
    assert api.get(f"/api/runs/{run_id}/regions").json() == json.loads(json.dumps(want.regions))
    assert iterations == list(range(1, ITERATIONS + 1))
    for k, frm in enumerate((25, 75, 100)):
        name = ("w1", "w2", "finisher")[k]
        log = procs.worker_log(name)
        assert f"resuming from the checkpoint at iteration {frm}" in log, log
        assert f"resumed at iteration {frm} by restoring its state" in log, log


def test_a_stored_checkpoint_that_no_longer_verifies_means_starting_over(procs: Procs) -> None:
    """A checkpoint altered in storage (here: its format version) is refused by the worker that
    would resume from it: discarded on the server, the run given back and started over from
    iteration 1, said in the worker's log, and still ending as the uninterrupted run."""
    settings = RunSettings(algorithm="Random-PB", seed=7, iterations=100, evaluation=SMALL_EVAL)
    batches: list[EpisodeBatch] = []
    want = runner.run(settings, on_batch=batches.append)
    srv, api, run_id = killed_past_its_checkpoint(procs, settings)
    con = sqlite3.connect(srv.data_dir / DB_FILENAME)
    with con:
        (data,) = con.execute(
            "SELECT data FROM run_checkpoints WHERE run_id = ?", (run_id,)
        ).fetchone()
        doc = json.loads(data)
        doc["version"] = 99
        con.execute("UPDATE run_checkpoints SET data = ?", (json.dumps(doc).encode(),))
    con.close()
    last = procs.worker(srv.url, srv.token, "finisher", "--checkpoint-every", str(EVERY))
    wait_for(lambda: run_of(api, run_id)["status"] == "succeeded", 120, "the run to finish")
    last.terminate()
    log = procs.worker_log("finisher")
    assert "format version 99" in log and "starting over from iteration 1" in log, log
    curves, digest, iterations = stored(api, run_id)
    assert digest == EpisodeBatch.concatenate(batches).digest() and curves == want.curves
    assert iterations == list(range(1, settings.iterations + 1))


def test_a_stored_state_that_does_not_verify_means_replaying_the_kept_log(procs: Procs) -> None:
    """A state altered in storage (one byte of it): the worker that resumes refuses it, says so,
    replays the kept log to the checkpoint instead and still ends as the uninterrupted run."""
    settings = RunSettings(algorithm="IM-PB", seed=7, iterations=100, evaluation=SMALL_EVAL)
    batches: list[EpisodeBatch] = []
    want = runner.run(settings, on_batch=batches.append)
    srv, api, run_id = killed_past_its_checkpoint(procs, settings)
    con = sqlite3.connect(srv.data_dir / DB_FILENAME)
    with con:
        sha, seq, data = con.execute(
            "SELECT sha256, seq, data FROM run_state_chunks WHERE run_id = ? ORDER BY seq",
            (run_id,),
        ).fetchone()
        damaged = bytearray(data)
        damaged[len(damaged) // 2] ^= 0x10
        con.execute(
            "UPDATE run_state_chunks SET data = ? WHERE run_id = ? AND sha256 = ? AND seq = ?",
            (bytes(damaged), run_id, sha, seq),
        )
    con.close()
    last = procs.worker(srv.url, srv.token, "finisher", "--checkpoint-every", str(EVERY), *EXACT)
    wait_for(lambda: run_of(api, run_id)["status"] == "succeeded", 120, "the run to finish")
    last.terminate()
    log = procs.worker_log("finisher")
    assert "resuming from the checkpoint at iteration 50" in log, log
    assert "digest does not verify" in log and "replaying the log to iteration 50" in log, log
    curves, digest, iterations = stored(api, run_id)
    assert digest == EpisodeBatch.concatenate(batches).digest() and curves == want.curves
    assert iterations == list(range(1, settings.iterations + 1))
