"""The queue on a real database: claim order, races, leases, cancel, re-queue, release."""

from __future__ import annotations

import threading
from datetime import timedelta

import pytest
from sqlalchemy import select

from server.db.engine import make_engine
from server.db.models import Run
from server.db.session import Database, utcnow
from server.errors import Conflict, InvalidInput, LeaseLost, WorkerBusy
from server.stores import queue
from server.stores import runs as store
from worker.settings import RunSettings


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


def _store_log(db: Database, run_id: int, lease_id: str, iterations: int = 5) -> None:
    from bench.synthetic import records
    from server.stores import episodes
    from worker.protocol import EpisodeBatch

    settings = RunSettings(algorithm="RandomPolicy", seed=0, iterations=iterations)
    batch = EpisodeBatch.from_records(records(settings, 0, iterations))
    episodes.store_chunk(db, run_id, lease_id, 0, batch.to_bytes())


def _curves(iterations: list[int], value: float = 0.5) -> dict:
    n = len(iterations)
    return {
        "iterations": iterations,
        "spaces": {f"Omega{i}": [value] * n for i in range(6)},
        "global": [value] * n,
    }


def test_a_run_completes_only_with_iterations_1_to_n_and_its_whole_schedule(
    db: Database,
) -> None:
    (run_id,) = _runs(db, 1)
    c = queue.claim(db, "w", 30)
    assert c is not None
    schedule = RunSettings(algorithm="RandomPolicy", iterations=5).evaluation.schedule(5)
    assert schedule == [0, 5]

    def complete(**kw: object) -> None:
        args = {"curves": _curves(schedule), "iterations_done": 5}
        args.update(kw)
        queue.complete(
            db, run_id, c.lease_id, analysis={}, regions={}, seconds=1, version="", **args
        )  # type: ignore[arg-type]

    _store_log(db, run_id, c.lease_id)
    with pytest.raises(Conflict, match="has 5 iterations, the worker reports 4 done"):
        complete(iterations_done=4)
    with pytest.raises(InvalidInput, match="whole evaluation schedule"):
        complete(curves=_curves([0]))
    junk = _curves(schedule)
    junk["spaces"]["Omega9"] = junk["spaces"].pop("Omega5")
    with pytest.raises(InvalidInput, match="missing Omega5; unknown 'Omega9'"):
        complete(curves=junk)
    with pytest.raises(InvalidInput, match=r"regions\.nowhere: not one of this run's spaces"):
        queue.complete(
            db,
            run_id,
            c.lease_id,
            curves=_curves(schedule),
            analysis={},
            regions={"nowhere": []},
            iterations_done=5,
            seconds=1,
            version="",
        )
    with db.transaction(write=False) as s:
        assert store.get_run(s, run_id).status == "running"  # nothing changed
    complete()
    with db.transaction(write=False) as s:
        run = store.get_run(s, run_id)
        assert (run.status, run.iteration, run.records) == ("succeeded", 5, 5)


def test_a_worker_name_holds_at_most_max_runs(db: Database) -> None:
    a, b, c = _runs(db, 3)
    first = queue.claim(db, "w", 30, max_runs=1)
    assert first is not None and first.run_id == a
    with pytest.raises(WorkerBusy, match=f"worker 'w' holds run {a} already"):
        queue.claim(db, "w", 30, max_runs=1)
    other = queue.claim(db, "other", 30, max_runs=1)
    assert other is not None and other.run_id == b
    queue.fail(db, a, first.lease_id, "boom")
    again = queue.claim(db, "w", 30, max_runs=1)
    assert again is not None and again.run_id == c
    two = queue.claim(db, "other", 30, max_runs=2)  # a larger bound: a second run
    assert two is None  # the queue is empty now, and that is not a refusal


def test_claims_racing_under_one_worker_name_win_at_most_the_bound(
    db_url: str, db: Database
) -> None:
    _runs(db, 6)
    dbs = [Database(make_engine(db_url)) for _ in range(6)]
    barrier = threading.Barrier(len(dbs))
    results: list[object] = [None] * len(dbs)

    def race(i: int) -> None:
        barrier.wait()
        try:
            results[i] = queue.claim(dbs[i], "same-name", 30, max_runs=1)
        except WorkerBusy as exc:
            results[i] = exc

    threads = [threading.Thread(target=race, args=(i,)) for i in range(len(dbs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    won = [r for r in results if isinstance(r, queue.Claimed)]
    assert len(won) == 1, results
    assert all(isinstance(r, WorkerBusy) for r in results if r not in won)
    with db.transaction(write=False) as s:
        running = s.scalars(select(Run.id).where(Run.status == "running")).all()
    assert len(running) == 1
    for d in dbs:
        d.dispose()


def _progress(db: Database, run_id: int) -> tuple:
    with db.transaction(write=False) as s:
        r = store.get_run(s, run_id)
        return (r.status, r.iteration, r.rate, r.errors, r.global_error, r.live_curves, r.records)


def test_a_requeued_run_shows_none_of_its_lost_attempts_progress(db: Database) -> None:
    """Re-queued by reap, by release, by release_worker_runs or by requeue; claimed again:
    iteration, rate, errors, global error and live curves of the lost attempt are gone."""
    (run_id,) = _runs(db, 1, max_attempts=10)
    cleared = ("queued", 0, None, None, None, None, 0)

    def claim_and_progress() -> str:
        c = queue.claim(db, "w", 30)
        assert c is not None
        _store_log(db, run_id, c.lease_id)
        queue.heartbeat(
            db,
            run_id,
            c.lease_id,
            30,
            iteration=5,
            rate=2.0,
            errors=ERRORS,
            global_error=0.35,
            curves=_curves([0, 5]),
        )
        assert _progress(db, run_id) == ("running", 5, 2.0, ERRORS, 0.35, _curves([0, 5]), 5)
        return c.lease_id

    claim_and_progress()
    assert queue.reap(db, utcnow() + timedelta(seconds=31)) == 1
    assert _progress(db, run_id) == cleared
    lease = claim_and_progress()
    queue.release(db, run_id, lease)
    assert _progress(db, run_id) == cleared
    claim_and_progress()
    assert queue.release_worker_runs(db, ["w"]) == 1
    assert _progress(db, run_id) == cleared
    lease = claim_and_progress()
    queue.cancel(db, run_id)
    queue.requeue(db, run_id)
    assert _progress(db, run_id) == cleared


def test_heartbeats_are_checked_against_the_run(db: Database) -> None:
    (run_id,) = _runs(db, 1)
    c = queue.claim(db, "w", 30)
    assert c is not None

    def beat(**kw: object) -> None:
        args: dict = {"iteration": 3, "rate": 1.0, "errors": ERRORS, "global_error": 0.35}
        args.update(kw)
        queue.heartbeat(db, run_id, c.lease_id, 30, **args)

    beat()
    with pytest.raises(InvalidInput, match="iteration: 6 is beyond this run's 5 iterations"):
        beat(iteration=6)
    with pytest.raises(Conflict, match="2 goes backwards"):
        beat(iteration=2)
    with pytest.raises(InvalidInput, match=r"errors: .*missing Omega5; unknown 'junk'"):
        beat(errors={**{k: v for k, v in ERRORS.items() if k != "Omega5"}, "junk": 1.0})
    with pytest.raises(InvalidInput, match=r"global_error: 0\.9 is not the mean"):
        beat(global_error=0.9)
    with pytest.raises(
        InvalidInput, match=r"curves.iterations: at iteration 3 .*\(\[0\]\), not \[0, 5\]"
    ):
        beat(curves=_curves([0, 5]))
    beat(iteration=5, curves=_curves([0]))  # the point at 5 not evaluated yet: taken
    beat(iteration=5, curves=_curves([0, 5]))
    queue.heartbeat(  # no progress yet (null iteration): only the lease is renewed
        db, run_id, c.lease_id, 30, iteration=None, rate=None, errors=None, global_error=None
    )
    assert _progress(db, run_id)[1] == 5
