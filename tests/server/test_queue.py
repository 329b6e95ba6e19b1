"""The queue on a real database: claim order, races, leases, cancel, re-queue, release."""

from __future__ import annotations

import threading
from datetime import timedelta

import pytest

from server import queue
from server import runs as store
from server.db.engine import make_engine
from server.db.session import Database, utcnow
from server.errors import Conflict, LeaseLost
from worker.protocol import RunSettings


def _complete(db: Database, run_id: int, lease_id: str) -> None:
    """A worker reporting 5 iterations done, with empty results."""
    queue.complete(
        db,
        run_id,
        lease_id,
        curves={},
        analysis={},
        regions={},
        iterations_done=5,
        seconds=1,
        version="",
    )


def _runs(db: Database, n: int, max_attempts: int = 2) -> list[int]:
    return [
        store.create_run(
            db, RunSettings(algorithm="RandomPolicy", seed=i, iterations=5), None, max_attempts
        ).id
        for i in range(n)
    ]


def test_claims_oldest_first_and_none_when_empty(db: Database) -> None:
    ids = _runs(db, 3)
    got = [queue.claim(db, "w", 30) for _ in range(3)]
    assert [c.run_id for c in got if c] == ids
    assert queue.claim(db, "w", 30) is None
    assert all(c and c.attempt == 1 for c in got)


def test_two_workers_racing_for_one_run_one_wins(db_url: str, db: Database) -> None:
    (run_id,) = _runs(db, 1)
    dbs = [Database(make_engine(db_url)) for _ in range(6)]
    barrier = threading.Barrier(len(dbs))
    results: list[object] = [None] * len(dbs)

    def race(i: int) -> None:
        barrier.wait()
        results[i] = queue.claim(dbs[i], f"racer-{i}", 30)

    threads = [threading.Thread(target=race, args=(i,)) for i in range(len(dbs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    winners = [r for r in results if r is not None]
    assert len(winners) == 1 and winners[0].run_id == run_id  # type: ignore[attr-defined]
    with db.transaction(write=False) as s:
        run = store.get_run(s, run_id)
        assert run.status == "running" and run.attempts == 1
    for d in dbs:
        d.dispose()


def test_expired_lease_requeues_then_fails_after_max_attempts(db: Database) -> None:
    (run_id,) = _runs(db, 1, max_attempts=2)
    first = queue.claim(db, "w1", 30)
    assert first is not None
    assert queue.reap(db, utcnow() + timedelta(seconds=10)) == 0  # lease still live
    assert queue.reap(db, utcnow() + timedelta(seconds=31)) == 1
    with db.transaction(write=False) as s:
        run = store.get_run(s, run_id)
        assert run.status == "queued" and run.worker is None and "lost its lease" in run.error
    # The dead worker comes back: its lease is gone, nothing it says is accepted.
    with pytest.raises(LeaseLost):
        queue.heartbeat(
            db, run_id, first.lease_id, 30, iteration=1, rate=None, errors=None, global_error=None
        )
    second = queue.claim(db, "w2", 30)
    assert second is not None and second.attempt == 2
    with pytest.raises(LeaseLost):
        _complete(db, run_id, first.lease_id)
    assert queue.reap(db, utcnow() + timedelta(seconds=31)) == 1
    with db.transaction(write=False) as s:
        run = store.get_run(s, run_id)
        assert run.status == "failed" and "gave up after 2 attempts" in run.error


ERRORS = {f"Omega{i}": 0.1 * (i + 1) for i in range(6)}  # mean 0.35


def test_heartbeat_renews_and_reports_progress(db: Database) -> None:
    (run_id,) = _runs(db, 1)
    c = queue.claim(db, "w", 30)
    assert c is not None
    cancelled, status, expires = queue.heartbeat(
        db,
        run_id,
        c.lease_id,
        30,
        iteration=3,
        rate=2.5,
        errors=ERRORS,
        global_error=0.35,
    )
    assert (cancelled, status) == (False, "running") and expires is not None
    with db.transaction(write=False) as s:
        run = store.get_run(s, run_id)
        assert (run.iteration, run.rate, run.errors, run.global_error) == (3, 2.5, ERRORS, 0.35)


def test_cancel_queued_and_running_then_requeue(db: Database) -> None:
    queued, running = _runs(db, 2)
    c = queue.claim(db, "w", 30)
    assert c is not None and c.run_id == queued
    # claim took the oldest; cancel it while running, and cancel the other while queued
    assert queue.cancel(db, queued).status == "cancelled"
    assert queue.cancel(db, running).status == "cancelled"
    cancelled, status, _ = queue.heartbeat(
        db, queued, c.lease_id, 30, iteration=1, rate=None, errors=None, global_error=None
    )
    assert cancelled and status == "cancelled"
    with pytest.raises(LeaseLost):
        _complete(db, queued, c.lease_id)
    with pytest.raises(Conflict):
        queue.cancel(db, queued)
    assert queue.claim(db, "w", 30) is None
    run = queue.requeue(db, running)
    assert run.status == "queued" and run.attempts == 0
    with pytest.raises(Conflict):
        queue.requeue(db, running)


def test_fail_and_release(db: Database) -> None:
    a, b = _runs(db, 2)
    ca = queue.claim(db, "w", 30)
    cb = queue.claim(db, "w", 30)
    assert ca and cb
    assert queue.fail(db, a, ca.lease_id, "Traceback: boom").status == "failed"
    released = queue.release(db, b, cb.lease_id)
    assert released.status == "queued" and released.attempts == 0
    again = queue.claim(db, "w2", 30)
    assert again is not None and again.run_id == b and again.attempt == 1
    assert queue.requeue(db, a).status == "queued"


def _holding(db: Database, worker: str) -> int | None:
    from server.db.models import Worker

    with db.transaction(write=False) as s:
        w = s.get(Worker, worker)
        return None if w is None else w.run_id


def test_a_worker_that_gives_its_run_back_holds_nothing(db: Database) -> None:
    a, b = _runs(db, 2)
    ca = queue.claim(db, "w1", 30)
    cb = queue.claim(db, "w2", 30)
    assert ca and cb and _holding(db, "w1") == a and _holding(db, "w2") == b
    queue.release(db, a, ca.lease_id)
    assert _holding(db, "w1") is None
    assert queue.release_worker_runs(db, ["w2"]) == 1
    assert _holding(db, "w2") is None


def test_a_run_completes_only_with_its_whole_log(db: Database) -> None:
    (run_id,) = _runs(db, 1)
    c = queue.claim(db, "w", 30)
    assert c is not None
    with pytest.raises(Conflict, match="0 episode records stored"):
        _complete(db, run_id, c.lease_id)
    with db.transaction(write=False) as s:
        assert store.get_run(s, run_id).status == "running"  # nothing changed
