"""Episode logs: chunks from real world executions, stored once, exported whole."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import re
import tracemalloc
from collections.abc import Callable

import numpy as np
import pytest

from bench.synthetic import records
from server.db.session import Database
from server.errors import Conflict, InvalidInput, LeaseLost
from server.stores import episodes, protocol_checks, queue
from server.stores import runs as store
from tests.helpers.npz_bomb import bomb, stored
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


def _peak(fn: Callable[[], object]) -> tuple[int, BaseException | None]:
    """The allocation peak (bytes, as tracemalloc sees numpy's and Python's) while ``fn`` runs,
    and what it raised."""
    tracemalloc.start()
    tracemalloc.reset_peak()
    raised: BaseException | None = None
    try:
        fn()
    except BaseException as exc:
        raised = exc
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    return peak, raised


def test_a_decompression_bomb_is_refused_before_it_is_inflated(db: Database) -> None:
    """A 1 MB ``savez_compressed`` batch declaring 10,000,000 x 13 policies: refused from its
    zip headers, the allocation peak far under 3 x the body + 50 MB (it was the 1 GB)."""
    data = bomb(EpisodeBatch.from_records(records(SETTINGS, 0, 10)))
    assert len(data) < 2_000_000
    peak, raised = _peak(lambda: protocol_checks.read_batch(data, SETTINGS))
    assert isinstance(raised, InvalidInput), raised
    assert "iteration.npy is compressed" in raised.message
    assert peak < 3 * len(data) + 50_000_000
    run_id, lease = _claimed(db)
    with pytest.raises(InvalidInput, match="compressed"):
        episodes.store_chunk(db, run_id, lease, 0, data)
    assert episodes.chunk_seqs(db, run_id) == []


def test_declared_shapes_are_checked_before_an_array_is_read(db: Database) -> None:
    """A plain batch whose headers declare more than its bytes hold, or shapes no batch of the
    run has, is refused from the headers, naming the field."""
    batch = EpisodeBatch.from_records(records(SETTINGS, 0, 10))
    rows = batch.policies.shape[0]
    cases = [
        (stored(batch, policies=("float64", (10_000_000, 13))), "field policies declares shape"),
        (stored(batch, outcomes=("float64", (rows * 3, 6))), "rows have 6"),
        (stored(batch, sizes=("int8", (20,))), "sizes: the batch's array must be int16"),
        (stored(batch, goal=("float64", (5, 8))), r"goal: the batch's array has shape \(5, 8\)"),
        (stored(batch, mode=("int16", (5,))), "mode: the batch's array must be int8"),
        (stored(batch, iteration=("int32", (20,))), "iteration: the batch's array must be int64"),
    ]
    run_id, lease = _claimed(db)
    for data, match in cases:
        peak, raised = _peak(lambda data=data: protocol_checks.read_batch(data, SETTINGS))
        assert isinstance(raised, InvalidInput), (match, raised)
        assert re.search(match, raised.message), (match, raised.message)
        assert peak < 3 * len(data) + 50_000_000
        with pytest.raises(InvalidInput, match=match):
            episodes.store_chunk(db, run_id, lease, 0, data)
    longer = EpisodeBatch.from_records(records(SETTINGS, 0, 61))
    with pytest.raises(InvalidInput, match="declares 61 records, this run has 60 iterations"):
        episodes.store_chunk(db, run_id, lease, 0, longer.to_bytes())
    assert episodes.chunk_seqs(db, run_id) == []
    assert episodes.store_chunk(db, run_id, lease, 0, stored(batch)) == (True, 10)


def test_reading_a_large_batch_allocates_under_three_times_its_size() -> None:
    """The whole check of a genuine 25 MB batch (headers, arrays, the run's checks, the
    digest) allocates under 3 x the body + 50 MB."""
    settings = RunSettings(algorithm="RandomPolicy", seed=7, iterations=25_000)
    m, n = 10_000, 10
    rows = m * n
    batch = EpisodeBatch(
        iteration=np.arange(1, m + 1, dtype=np.int64),
        strategy=np.zeros(m, dtype=np.int8),
        mode=np.full(m, -1, dtype=np.int8),
        goal_space=np.full(m, -1, dtype=np.int8),
        goal=np.full((m, 4), np.nan),
        exploration=np.zeros(m, dtype=np.int8),
        proc_spaces=np.full((m, 2), -1, dtype=np.int8),
        proc_subtasks=np.full((m, 4, 4), np.nan),
        sizes=np.full(m, n, dtype=np.int16),
        policies=np.linspace(-1, 1, rows * 13).reshape(rows, 13),
        outcomes=np.full((rows, TOTAL_DIM), np.nan),
    )
    data = batch.to_bytes()
    del batch
    assert len(data) > 25_000_000

    def read() -> None:
        got = protocol_checks.read_batch(data, settings)
        protocol_checks.check_batch(got, settings, 0)
        got.digest()

    peak, raised = _peak(read)
    assert raised is None, raised
    assert peak < 3 * len(data) + 50_000_000
