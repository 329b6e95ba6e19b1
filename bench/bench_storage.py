"""Storing a 25,000-iteration episode log into SQLite, and reading it back (records per second).

The log is genuine: seeded random policies executed by the world (``bench.synthetic``), in
batches of 500 as a worker uploads them; storing goes through
``server.stores.episodes.store_chunk``, the upload endpoint's code (parse, check, digest, insert),
without HTTP. Target: >= 20,000/s.

    .venv/bin/python -m bench.bench_storage [--iterations 25000] [--batch 500]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bench.synthetic import records
from server.app import open_database
from server.settings import Settings
from server.stores import episodes, queue
from server.stores import runs as store
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=25_000)
    p.add_argument("--batch", type=int, default=500)
    args = p.parse_args()
    settings = RunSettings(algorithm="RandomPolicy", seed=0, iterations=args.iterations)
    t0 = time.perf_counter()
    recs = records(settings, 0, args.iterations)
    blobs = [
        EpisodeBatch.from_records(recs[i : i + args.batch]).to_bytes()
        for i in range(0, len(recs), args.batch)
    ]
    size = sum(len(b) for b in blobs)
    print(f"generated {len(recs)} records ({size / 1e6:.1f} MB) in {time.perf_counter() - t0:.1f}s")

    with tempfile.TemporaryDirectory() as tmp:
        db = open_database(Settings(data_dir=Path(tmp)))
        store.create_run(db, settings, None, 1)
        claimed = queue.claim(db, "bench", 600)
        assert claimed is not None
        t0 = time.perf_counter()
        for seq, blob in enumerate(blobs):
            episodes.store_chunk(db, claimed.run_id, claimed.lease_id, seq, blob)
        store_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        log = episodes.load_log(db, claimed.run_id)
        load_s = time.perf_counter() - t0
        assert len(log) == len(recs)
        t0 = time.perf_counter()
        seqs = episodes.chunk_seqs(db, claimed.run_id)
        nd = sum(
            len(x) for x in episodes.ndjson_lines(episodes.iter_batches(db, claimed.run_id, seqs))
        )
        nd_s = time.perf_counter() - t0
        db.dispose()
    n = len(recs)
    print(
        f"store  {n} records in {len(blobs)} chunks: {store_s:.3f}s = {n / store_s:,.0f} records/s"
        f"  (target >= 20,000/s: {'PASS' if n / store_s >= 20_000 else 'FAIL'})"
    )
    print(f"load   whole log as one EpisodeBatch: {load_s:.3f}s = {n / load_s:,.0f} records/s")
    print(f"export NDJSON ({nd / 1e6:.1f} MB): {nd_s:.3f}s = {n / nd_s:,.0f} records/s")


if __name__ == "__main__":
    main()
