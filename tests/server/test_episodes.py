"""Episode logs: chunks from real world executions, stored once, exported whole."""

from __future__ import annotations

import csv
import dataclasses
import io
import json

import numpy as np
import pytest

from bench.synthetic import records
from server import episodes, queue
from server import runs as store
from server.db.session import Database
from server.errors import Conflict, InvalidInput, LeaseLost
from worker.protocol import EpisodeBatch, EpisodeRecord
from worker.settings import RunSettings
from worker.world.spaces import TOTAL_DIM

SETTINGS = RunSettings(algorithm="RandomPolicy", seed=7, iterations=60)


def _claimed(db: Database) -> tuple[int, str]:
    run = store.create_run(db, SETTINGS, None, 2)
    c = queue.claim(db, "w", 30)
    assert c is not None and c.run_id == run.id
    return run.id, c.lease_id


def _same(a: list[EpisodeRecord], b: list[EpisodeRecord]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.iteration == y.iteration and x.strategy == y.strategy
        np.testing.assert_array_equal(x.policy, y.policy)
        np.testing.assert_array_equal(x.outcomes, y.outcomes)


def test_store_and_export_round_trip(db: Database) -> None:
    run_id, lease = _claimed(db)
    recs = records(SETTINGS, 0, 60)
    for seq, start in enumerate(range(0, 60, 25)):
        batch = EpisodeBatch.from_records(recs[start : start + 25])
        assert episodes.store_chunk(db, run_id, lease, seq, batch.to_bytes())[0]
    _same(episodes.load_log(db, run_id).records(), recs)

    seqs = episodes.chunk_seqs(db, run_id)
    lines = b"".join(episodes.ndjson_lines(episodes.iter_batches(db, run_id, seqs))).splitlines()
    _same([EpisodeRecord.from_json(json.loads(line)) for line in lines], recs)

    text = b"".join(episodes.csv_lines(episodes.iter_batches(db, run_id, seqs))).decode()
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) == sum(r.size for r in recs)
    assert float(rows[0]["p0"]) == recs[0].policy[0, 0]
    assert float(rows[0]["Omega0.x"]) == recs[0].outcomes[0, 0]


def test_upload_sent_twice_is_stored_once(db: Database) -> None:
    run_id, lease = _claimed(db)
    data = EpisodeBatch.from_records(records(SETTINGS, 0, 10)).to_bytes()
    assert episodes.store_chunk(db, run_id, lease, 0, data) == (True, 10)
    assert episodes.store_chunk(db, run_id, lease, 0, data) == (False, 10)
    assert len(episodes.load_log(db, run_id)) == 10
    other = EpisodeBatch.from_records(records(SETTINGS, 10, 20)).to_bytes()
    with pytest.raises(Conflict, match="other content"):
        episodes.store_chunk(db, run_id, lease, 0, other)
    with pytest.raises(Conflict, match="expected upload 1"):
        episodes.store_chunk(db, run_id, lease, 5, other)
    with pytest.raises(InvalidInput, match="body"):
        episodes.store_chunk(db, run_id, lease, 1, b"not an npz")
    with pytest.raises(LeaseLost):
        episodes.store_chunk(db, run_id, "not-the-lease", 1, other)


def test_a_log_read_across_a_new_attempt_is_refused_not_cut_short(db: Database) -> None:
    run_id, lease = _claimed(db)
    recs = records(SETTINGS, 0, 60)
    for seq, start in enumerate(range(0, 60, 20)):
        batch = EpisodeBatch.from_records(recs[start : start + 20])
        episodes.store_chunk(db, run_id, lease, seq, batch.to_bytes())
    seqs = episodes.chunk_seqs(db, run_id)
    reading = episodes.iter_batches(db, run_id, seqs)
    assert len(next(reading)) == 20
    # Meanwhile the worker gives the run back and another claims it: a new attempt begins.
    queue.release(db, run_id, lease)
    again = queue.claim(db, "w2", 30)
    assert again is not None and again.run_id == run_id
    with pytest.raises(Conflict, match="re-queued while its log was read"):
        list(reading)


def _bad(batch: EpisodeBatch, **changes: np.ndarray) -> bytes:
    return dataclasses.replace(batch, **changes).to_bytes()


def test_a_batch_continues_the_stored_log_exactly(db: Database) -> None:
    """Iterations contiguous from 1, within the run's 60, each once: a re-sent batch is taken
    as before, any other batch touching stored iterations is refused (409), a gap too."""
    run_id, lease = _claimed(db)
    recs = records(SETTINGS, 0, 60)
    first = EpisodeBatch.from_records(recs[:10]).to_bytes()
    assert episodes.store_chunk(db, run_id, lease, 0, first) == (True, 10)
    assert episodes.store_chunk(db, run_id, lease, 0, first) == (False, 10)  # re-sent
    again = EpisodeBatch.from_records(recs[5:15]).to_bytes()  # 6..15: overlaps 1..10
    with pytest.raises(
        Conflict, match=r"records 6..15 overlap the stored log \(iterations 1..10\)"
    ):
        episodes.store_chunk(db, run_id, lease, 1, again)
    same_again = EpisodeBatch.from_records(recs[:10]).to_bytes()
    with pytest.raises(Conflict, match="overlap"):  # the same records under the next seq
        episodes.store_chunk(db, run_id, lease, 1, same_again)
    gap = EpisodeBatch.from_records(recs[20:30]).to_bytes()
    with pytest.raises(Conflict, match="iteration 11 comes next"):
        episodes.store_chunk(db, run_id, lease, 1, gap)
    batch = EpisodeBatch.from_records(recs[10:20])
    for iteration, match in [
        (np.arange(10**12, 10**12 + 10), r"outside this run's iterations 1..60"),
        (np.arange(51, 61) + 10, r"outside this run's iterations 1..60"),
        (np.array([11, 12, 13, 13, 14, 15, 16, 17, 18, 19]), "consecutive iterations"),
        (np.arange(20, 10, -1), "consecutive iterations"),
    ]:
        with pytest.raises(InvalidInput, match=match):
            episodes.store_chunk(db, run_id, lease, 1, _bad(batch, iteration=iteration))
    assert episodes.store_chunk(db, run_id, lease, 1, batch.to_bytes()) == (True, 20)
    assert [r.iteration for r in episodes.load_log(db, run_id).records()] == list(range(1, 21))


def test_a_batch_has_the_worlds_widths_and_finite_numbers(db: Database) -> None:
    run_id, lease = _claimed(db)
    batch = EpisodeBatch.from_records(records(SETTINGS, 0, 10))
    pol, out, goal = batch.policies, batch.outcomes, batch.goal
    nan_policy = pol.copy()
    nan_policy[3, 4] = np.nan
    big_policy = pol.copy()
    big_policy[0, 0] = 1.5
    inf_outcome = out.copy()
    inf_outcome[2, 0] = np.inf
    partly = out.copy()
    partly[0, 1] = np.nan  # Omega0 (x, y, z): y missing, x and z there
    stray_goal = goal.copy()
    stray_goal[0, 0] = 0.5  # a goal without a goal space
    cases = [
        ({"policies": pol[:, :7]}, "world has 13 parameters, the batch's have 7"),
        ({"policies": nan_policy}, "not a finite number in \\[-1, 1\\]"),
        ({"policies": big_policy}, "iteration 1 has a parameter that is not a finite number"),
        ({"outcomes": inf_outcome}, "infinite value"),
        ({"outcomes": partly}, "iteration 1 reaches Omega0 only in part"),
        ({"goal": stray_goal}, "goal: iteration 1's goal must have no goal"),
        ({"sizes": np.full(10, 11, dtype=np.int16)}, None),  # offsets no longer match: a 422
    ]
    for changes, match in cases:
        with pytest.raises(InvalidInput, match=match):
            episodes.store_chunk(db, run_id, lease, 0, _bad(batch, **changes))
    with pytest.raises(InvalidInput, match="max_policy_size is 10"):
        long = EpisodeBatch.from_records(
            [
                dataclasses.replace(
                    r, policy=np.zeros((11, 13)), outcomes=np.full((11, TOTAL_DIM), np.nan)
                )
                for r in records(SETTINGS, 0, 1)
            ]
        )
        episodes.store_chunk(db, run_id, lease, 0, long.to_bytes())
    assert episodes.chunk_seqs(db, run_id) == []  # nothing refused was stored
    assert episodes.store_chunk(db, run_id, lease, 0, batch.to_bytes()) == (True, 10)


def test_a_new_attempt_keeps_the_log_up_to_resume_from(db: Database) -> None:
    """Contract 2: the lease holder sets resume_from within the stored prefix; the next claim
    keeps iterations 1..resume_from (cutting the batch across it), the rest goes, and the new
    attempt continues with iteration resume_from + 1 under seq next_seq."""
    run_id, lease = _claimed(db)
    recs = records(SETTINGS, 0, 60)
    for seq, start in enumerate(range(0, 40, 20)):  # 1..20, 21..40
        episodes.store_chunk(
            db, run_id, lease, seq, EpisodeBatch.from_records(recs[start : start + 20]).to_bytes()
        )
    with pytest.raises(InvalidInput, match=r"contiguous prefix \(iterations 1..40\)"):
        queue.set_resume_from(db, run_id, lease, 41)
    with pytest.raises(LeaseLost):
        queue.set_resume_from(db, run_id, "not-the-lease", 30)
    assert queue.set_resume_from(db, run_id, lease, 30).resume_from == 30
    queue.release(db, run_id, lease)  # the run is queued with its kept prefix only
    with db.transaction(write=False) as s:
        run = store.get_run(s, run_id)
        assert (run.status, run.records, run.iteration, run.next_seq) == ("queued", 30, 30, 2)
    again = queue.claim(db, "w2", 30)
    assert again is not None and (again.resume_from, again.next_seq) == (30, 2)
    _same(episodes.load_log(db, run_id).records(), recs[:30])
    with pytest.raises(Conflict, match="overlap"):
        episodes.store_chunk(
            db, run_id, again.lease_id, 2, EpisodeBatch.from_records(recs[20:40]).to_bytes()
        )
    for seq, start in [(2, 30), (3, 45)]:  # 31..45, 46..60
        rest = EpisodeBatch.from_records(recs[start : start + 15 if start == 30 else 60])
        episodes.store_chunk(db, run_id, again.lease_id, seq, rest.to_bytes())
    _same(episodes.load_log(db, run_id).records(), recs)
    # A re-queued run (from scratch) forgets it.
    queue.fail(db, run_id, again.lease_id, "boom")
    assert queue.requeue(db, run_id).resume_from == 0
    third = queue.claim(db, "w3", 30)
    assert third is not None and (third.resume_from, third.next_seq) == (0, 0)
    assert episodes.chunk_seqs(db, run_id) == []
