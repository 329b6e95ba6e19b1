"""Episode logs: chunks from real world executions, stored once, exported whole."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from bench.synthetic import records
from server import episodes, queue
from server import runs as store
from server.db.session import Database
from server.errors import Conflict, InvalidInput, LeaseLost
from worker.protocol import EpisodeBatch, EpisodeRecord, RunSettings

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
