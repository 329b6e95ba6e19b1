"""Benchmark of the episode export: NDJSON and CSV of a 25,000-record IM-PB log.

    .venv/bin/python -m bench.bench_export [--iterations 25000] [--batch 500]

Runs IM-PB for ``--iterations`` iterations (the log to export, in batches of ``--batch`` records
as a worker uploads them), then times ``server.stores.episodes.ndjson_lines`` and ``csv_lines`` over
it (the server's export minus the database reads, which ``bench_storage`` measures). Prints wall
and CPU seconds, the output size and the load average (the machine may be shared).
Target: NDJSON <= 0.5 s.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OMP_NUM_THREADS", "1")

from server.stores.episodes import csv_lines, ndjson_lines
from worker.learners import make_learner
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--batch", type=int, default=500)
    args = parser.parse_args(argv)
    learner = make_learner(RunSettings(algorithm="IM-PB", seed=0, iterations=args.iterations))
    batches = []
    for start in range(0, args.iterations, args.batch):
        batches.append(
            EpisodeBatch.from_records(learner.run(min(args.batch, args.iterations - start)))
        )
    # The first NDJSON batch of a process loads the compiled layout loop from numba's cache
    # (or compiles it, once per machine): a server pays that once, timed apart here.
    wall = time.perf_counter()
    b"".join(ndjson_lines(iter(batches[:1])))
    print(
        f"first ndjson batch of the process (numba cache load): {time.perf_counter() - wall:.2f} s"
    )
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'format':<8}{'records':>9}{'wall (s)':>10}{'cpu (s)':>9}{'MB':>8}")
    for name, lines in (("ndjson", ndjson_lines), ("csv", csv_lines)):
        wall, cpu = time.perf_counter(), time.process_time()
        size = sum(len(chunk) for chunk in lines(iter(batches)))
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        print(
            f"{name:<8}{args.iterations:>9}{wall:>10.2f}{cpu:>9.2f}{size / 1e6:>8.1f}", flush=True
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
