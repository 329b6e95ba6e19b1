"""The server killed in mid-sweep, and its disk full: real uvicorn and ``impb worker`` processes.

- SIGKILL the server while workers run a sweep, start it again on the same data directory and
  port: the workers wait and retry, every run ends succeeded with exactly the records and curves
  of an uninterrupted run, everything acknowledged before the kill is still there, and SQLite's
  ``PRAGMA integrity_check`` says ok (right after the kill and at the end).
- The data directory on a small tmpfs that fills up: writes answer 507 with a message, reads
  keep being served, nothing acknowledged is lost, and writes work again once space is freed.
"""

from __future__ import annotations

import errno
import shutil
import subprocess
import time
from pathlib import Path

import httpx
import pytest

from bench.synthetic import run as synthetic_run
from server.settings import DB_FILENAME
from tests.helpers.procs import Procs, integrity_check, run_of, wait_for
from tests.helpers.run_results import expected, stored
from tests.helpers.worker_with import SYNTHETIC
from worker.settings import RunSettings

ALGORITHMS = ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"]


def test_server_sigkilled_mid_sweep_and_restarted_loses_nothing(procs: Procs) -> None:
    iterations = 120
    # The lease outlasts a restart slowed by load: the test is about riding the outage out.
    srv = procs.server(IMPB_LEASE_SECONDS=60, IMPB_REAP_INTERVAL=0.2)
    api = srv.api()
    exp = api.post(
        "/api/experiments",
        json={
            "name": "killed",
            "algorithms": ALGORITHMS,
            "seeds": [0, 1],
            "settings": {"iterations": iterations},
        },
    ).json()
    runs = {r["id"]: r for r in exp["runs"]}
    want = {
        rid: expected(
            RunSettings(algorithm=r["algorithm"], seed=r["seed"], iterations=iterations),
            synthetic_run,
        )
        for rid, r in runs.items()
    }
    slow = {"IMPB_SYNTHETIC_DELAY": "0.01"}  # about 1.5 s a run
    for i in range(2):
        procs.worker(srv.url, srv.token, f"w{i}", "--batch-size", "20", env=slow, run_fn=SYNTHETIC)

    def listing() -> list[dict]:
        got = api.get("/api/runs", params={"experiment_id": exp["id"]}).json()["items"]
        return got

    def mid_sweep() -> list[dict] | None:
        rows = listing()
        done = [r for r in rows if r["status"] == "succeeded"]
        busy = [r for r in rows if r["status"] == "running" and r["records"] > 0]
        return rows if done and busy and len(done) < len(rows) - 2 else None

    before = wait_for(mid_sweep, 60, "a sweep under way")
    acked_done = {r["id"]: stored(api, r["id"]) for r in before if r["status"] == "succeeded"}
    acked_records = {r["id"]: r["records"] for r in before}
    api.close()

    srv.kill()  # mid-sweep: workers are uploading and heart-beating
    assert integrity_check(srv.data_dir / DB_FILENAME) == "ok"
    time.sleep(2.0)  # the workers meet refused connections for a while
    srv.start()  # same data directory, same port
    api = srv.api()

    def all_done() -> bool:
        rows = listing()
        assert not {r["status"] for r in rows} - {"queued", "running", "succeeded"}, rows
        return all(r["status"] == "succeeded" for r in rows)

    wait_for(all_done, 90, "every run of the sweep to succeed")
    for row in listing():
        curves, digest, its = stored(api, row["id"])
        assert (curves, digest) == want[row["id"]], row
        assert row["records"] == iterations == len(set(its))
        assert row["records"] >= acked_records[row["id"]]
        assert row["attempts"] == 1, row  # the workers rode the outage out, nothing was re-run
    for rid, before_kill in acked_done.items():
        assert stored(api, rid) == before_kill
    assert any("unavailable" in procs.worker_log(f"w{i}") for i in range(2))
    assert integrity_check(srv.data_dir / DB_FILENAME) == "ok"


# -- a full disk ----------------------------------------------------------------------------------
@pytest.fixture
def small_disk(tmp_path: Path) -> Path:
    """A 24 MB tmpfs (``mount -t tmpfs``: needs root or CAP_SYS_ADMIN)."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount(8) on this machine: a small tmpfs cannot be made")
    got = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(mnt)],
        capture_output=True,
        text=True,
    )
    if got.returncode != 0:
        pytest.skip(f"mount -t tmpfs not permitted here ({got.stderr.strip()}): needs root")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def fill(path: Path) -> int:
    """Write ``path`` until the disk refuses (ENOSPC); returns the bytes written."""
    written = 0
    with open(path, "wb", buffering=0) as fh:
        for size in (1 << 20, 1 << 16, 1 << 12, 1 << 9):
            block = b"\0" * size
            while True:
                try:
                    written += fh.write(block)
                except OSError as exc:
                    if exc.errno != errno.ENOSPC:
                        raise
                    break
    return written


def test_full_disk_answers_507_serves_reads_and_recovers(procs: Procs, small_disk: Path) -> None:
    srv = procs.server(small_disk / "data", IMPB_LEASE_SECONDS=30, IMPB_REAP_INTERVAL=0.5)
    api = srv.api()
    short = RunSettings(algorithm="RandomPolicy", seed=1, iterations=40)
    long = RunSettings(algorithm="RandomPolicy", seed=2, iterations=300)
    want_short = expected(short, synthetic_run)
    want_long = expected(long, synthetic_run)
    ids = [
        api.post("/api/runs", json={"settings": s.model_dump(mode="json")}).json()["id"]
        for s in (short, long)
    ]
    # The long run takes about 30 s: it is still running after the disk is filled and the
    # loop below has met its refusal, however slowly that goes.
    slow = {"IMPB_SYNTHETIC_DELAY": "0.1"}
    procs.worker(srv.url, srv.token, "w", "--batch-size", "20", env=slow, run_fn=SYNTHETIC)
    wait_for(
        lambda: run_of(api, ids[0])["status"] == "succeeded" and run_of(api, ids[1])["records"],
        60,
        "the first run to finish and the second to upload",
    )

    filler = small_disk / "filler"
    assert fill(filler) > 0
    acked: list[int] = []
    probe = {"algorithm": "RandomPolicy", "iterations": 10}
    refusal: httpx.Response | None = None
    for _ in range(400):  # SQLite fills the pages it already has before it needs a new one
        r = api.post("/api/runs", json={"settings": {**probe, "seed": len(acked)}})
        if r.status_code == 201:
            acked.append(r.json()["id"])
            continue
        refusal = r
        break
    assert refusal is not None, "the full disk never refused a write"
    assert refusal.status_code == 507, refusal.text
    assert refusal.json()["code"] == "storage_full"
    assert "disk is full" in refusal.json()["detail"]

    # Reads are served while the disk stays full.
    assert api.get("/api/health").status_code == 200
    listed = api.get("/api/runs", params={"limit": 1000})
    assert listed.status_code == 200
    assert {r["id"] for r in listed.json()["items"]} >= {*ids, *acked}
    assert stored(api, ids[0])[:2] == want_short
    assert httpx.get(f"{srv.url}/runs", timeout=10).status_code == 200  # a dashboard page
    assert api.get(f"/api/runs/{ids[1]}").json()["status"] == "running"

    filler.unlink()  # space returns
    wait_for(lambda: run_of(api, ids[1])["status"] == "succeeded", 90, "the long run to finish")
    curves, digest, its = stored(api, ids[1])
    assert (curves, digest) == want_long  # the worker kept the refused batches and re-sent them
    assert len(its) == 300 == len(set(its))
    assert api.post("/api/runs", json={"settings": probe}).status_code == 201
    for rid in acked:  # acknowledged while the disk was filling: all there
        assert run_of(api, rid)["id"] == rid
    assert integrity_check(srv.data_dir / DB_FILENAME) == "ok"
