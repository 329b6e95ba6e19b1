"""The race ``queue.reap`` guards against, on PostgreSQL: two servers reaping and claiming at once.

Two ``Database`` engines (two server processes' connection pools) on one PostgreSQL schema,
each with a reaper thread sweeping without pause and two worker threads claiming runs with a
50 ms lease, renewing it a few times and then abandoning it, so leases expire, are reaped and
claimed again all the time, while heartbeats renew leases a reaper has just read as expired.
What must hold whatever the interleaving (no timing decides the verdict):

- no run is held by two leases: each (run, attempt) is claimed once, each lease id is new;
- a lease is never taken while it is live: a worker told its lease is lost learns it only
  after the lease's last known expiry (a reap that read the lease as expired before a heartbeat
  renewed it must not re-queue it: ``reap`` re-tests lease and expiry in its UPDATE);
- none is lost: at the end every run is queued or held by the lease of its last claim, its
  attempts count every claim, and each can be claimed once more.

It already holds in the code: this test is a guard. PostgreSQL only (READ COMMITTED, row locks:
SQLite's write transactions are serial and cannot interleave like this).
"""

from __future__ import annotations

import os
import threading
import time
import uuid
from collections.abc import Iterator
from datetime import datetime, timedelta
from pathlib import Path

import pytest
from sqlalchemy import create_engine, select, text
from sqlalchemy.engine import make_url

from server.app import open_database
from server.db.engine import make_engine
from server.db.models import Run
from server.db.session import Database, utcnow
from server.errors import LeaseLost, StorageError, WorkerBusy
from server.settings import Settings
from server.stores import queue
from server.stores import runs as store
from tests.helpers.databases import PG_ENV
from worker.settings import RunSettings

pytestmark = pytest.mark.skipif(
    not os.environ.get(PG_ENV),
    reason=f"the reap/claim race needs PostgreSQL (READ COMMITTED, two pools): set {PG_ENV}",
)

LEASE = 0.05
RUNS = 4
ROUNDS = 120  # claim attempts per worker thread, at least
MIN_SECONDS = 2.0  # and for at least 40 leases, so leases expire however fast the rounds go
BEATS = 3


@pytest.fixture
def pg_url(pg_database: str | None, tmp_path: Path) -> Iterator[str]:
    assert pg_database is not None
    schema = f"race_{uuid.uuid4().hex[:10]}"
    admin = create_engine(pg_database, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE SCHEMA "{schema}"'))
    url = make_url(pg_database).update_query_dict({"options": f"-csearch_path={schema}"})
    rendered = url.render_as_string(hide_password=False)
    open_database(Settings(data_dir=tmp_path, database_url=rendered)).dispose()  # migrated
    try:
        yield rendered
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


def test_two_servers_reaping_and_claiming_never_double_lease_or_lose_a_run(pg_url: str) -> None:
    servers = [Database(make_engine(pg_url)) for _ in range(2)]
    ids = [
        store.create_run(
            servers[0], RunSettings(algorithm="RandomPolicy", seed=i, iterations=5), None, 10**6
        ).id
        for i in range(RUNS)
    ]
    claims: list[tuple[int, int, str, str]] = []  # (run, attempt, lease, worker)
    violations: list[str] = []
    errors: list[BaseException] = []
    lock = threading.Lock()
    stop = threading.Event()

    def reaper(db: Database) -> None:
        try:
            while not stop.is_set():
                try:
                    queue.reap(db)
                except StorageError:
                    continue  # a serialization hiccup is retried by the real reaper too
        except BaseException as exc:  # reported below
            errors.append(exc)

    def worker(db: Database, name: str) -> None:
        try:
            rounds, until = 0, time.monotonic() + MIN_SECONDS
            while rounds < ROUNDS or time.monotonic() < until:
                rounds += 1
                before = utcnow()
                try:
                    c = queue.claim(db, name, LEASE, max_runs=1)
                except WorkerBusy:
                    continue  # its abandoned run is not reaped yet
                if c is None:
                    continue
                with lock:
                    claims.append((c.run_id, c.attempt, c.lease_id, name))
                expires: datetime = before + timedelta(seconds=LEASE)  # a lower bound
                for _ in range(BEATS):
                    try:
                        _, _, renewed = queue.heartbeat(
                            db, c.run_id, c.lease_id, LEASE,
                            iteration=None, rate=None, errors=None, global_error=None,
                        )  # fmt: skip
                    except LeaseLost:
                        told = utcnow()
                        if told < expires:
                            violations.append(
                                f"run {c.run_id} attempt {c.attempt}: lease lost at {told}, "
                                f"live until {expires}"
                            )
                        break
                    assert renewed is not None
                    expires = renewed
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=reaper, args=(db,)) for db in servers]
    workers = [
        threading.Thread(target=worker, args=(db, f"s{i}-w{k}"))
        for i, db in enumerate(servers)
        for k in range(2)
    ]
    for t in threads + workers:
        t.start()
    for t in workers:
        t.join()
    stop.set()
    for t in threads:
        t.join()
    assert errors == []
    assert violations == []
    keys = [(run, attempt) for run, attempt, _, _ in claims]
    assert len(keys) == len(set(keys)), "a run was claimed twice under one attempt"
    assert len({lease for _, _, lease, _ in claims}) == len(claims)
    assert len(claims) > 2 * RUNS  # leases did expire and were claimed again
    db = servers[0]
    with db.transaction(write=False) as s:
        for run_id in ids:
            run = store.get_run(s, run_id)
            mine = sorted((a, lease, w) for r, a, lease, w in claims if r == run_id)
            assert run.attempts == len(mine) and [a for a, _, _ in mine] == list(
                range(1, len(mine) + 1)
            )
            assert run.status in ("queued", "running"), run.status
            if run.status == "running":
                assert (run.lease_id, run.worker) == mine[-1][1:]
            else:
                assert run.lease_id is None and run.worker is None
    # Nothing is lost: once the leases end, every run is claimed once more, by one worker each.
    assert queue.reap(db, utcnow() + timedelta(seconds=60)) >= 0
    again = [queue.claim(db, f"final-{i}", 30) for i in range(RUNS + 1)]
    assert sorted(c.run_id for c in again if c) == sorted(ids) and again[-1] is None
    for d in servers:
        d.dispose()


def test_a_reap_commits_each_run_on_its_own_so_it_never_waits_holding_another(pg_url: str) -> None:
    """Two expired runs, the second's row locked by another transaction (a heartbeat, another
    reaper): the reap commits the first run's re-queue before it waits on the second. A reap
    holding the first while waiting on the second is one half of a deadlock: two reapers in
    different orders with a heartbeat queued between them."""
    db = Database(make_engine(pg_url))
    ids = [
        store.create_run(
            db, RunSettings(algorithm="RandomPolicy", seed=i, iterations=5), None, 10**6
        ).id
        for i in range(2)
    ]
    held = [queue.claim(db, f"w{i}", 30, max_runs=1) for i in range(2)]
    assert sorted(c.run_id for c in held if c) == ids
    other = Database(make_engine(pg_url))
    result: list[int] = []
    errors: list[BaseException] = []

    def sweep() -> None:
        try:
            result.append(queue.reap(db, utcnow() + timedelta(seconds=60)))
        except BaseException as exc:  # reported below
            errors.append(exc)

    sweeper = threading.Thread(target=sweep)
    with other.transaction() as lock:
        lock.get(Run, ids[1], with_for_update=True)
        sweeper.start()
        until = time.monotonic() + 60  # a bound for a hung sweep; a passing one is milliseconds
        while _status(other, ids[0]) != "queued" and time.monotonic() < until:
            time.sleep(0.02)
        first = _status(other, ids[0])
        waiting = sweeper.is_alive()
    sweeper.join()
    assert errors == []
    assert (first, waiting) == ("queued", True), "the first run's re-queue waited on the second"
    assert result == [2]
    assert [_status(other, i) for i in ids] == ["queued", "queued"]
    for d in (db, other):
        d.dispose()


def _status(db: Database, run_id: int) -> str:
    with db.transaction(write=False) as s:
        return str(s.scalar(select(Run.status).where(Run.id == run_id)))
