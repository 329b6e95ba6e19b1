"""One learner's timed run, in a process of its own, for a tree given on the command line.

    python bench/learner_driver.py ROOT ALGORITHM ITERATIONS LONG [--seed 0]

``ROOT`` is the repository whose ``worker`` is imported (this worktree, or a reference
commit's: ``bench.reference_tree``); the stepping below uses only the learners' public API that
both have had since 47337ee (``make_learner(RunSettings(...))``, ``step()``, and records batched
by ``EpisodeBatch.from_records`` in 500s, as a worker uploads them), so that the two sides are
timed by the same code. One core (``OMP_NUM_THREADS=1``), CPU seconds. Prints one JSON line:
``cpu`` (the first ``ITERATIONS``), and with ``LONG`` >= 12,000 ``cpu_long`` and ``kb_per_it``,
the growth of max RSS per iteration from 10,000 to ``LONG``, and ``worker`` (where it came from).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
# Appended, not first: the tree under test is put first by import_worker, and a spawned pool
# process, which runs this module again as its main, must keep finding that tree's ``worker``.
if str(Path(__file__).resolve().parents[1]) not in sys.path:
    sys.path.append(str(Path(__file__).resolve().parents[1]))

from bench.reference_tree import import_worker

BATCH = 500


def _max_rss_kb() -> float:
    return float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)  # Linux: KB


def run(algorithm: str, iterations: int, long: int, seed: int) -> dict[str, float]:
    """Steps the learner ``max(iterations, long)`` times; CPU time after the first step."""
    from worker.learners import make_learner
    from worker.protocol import EpisodeBatch
    from worker.settings import RunSettings

    total = max(iterations, long)
    learner = make_learner(RunSettings(algorithm=algorithm, seed=seed, iterations=total))
    learner.step()  # compiled kernels loaded, first allocations made
    out: dict[str, float] = {}
    rss: dict[int, float] = {}
    pending = []
    cpu0 = time.process_time()
    for it in range(1, total + 1):
        pending.append(learner.step())
        if len(pending) == BATCH:
            EpisodeBatch.from_records(pending)
            pending = []
        if it == iterations:
            out["cpu"] = time.process_time() - cpu0
        if it in (10_000, long):
            rss[it] = _max_rss_kb()
    if long >= 12_000:
        out["cpu_long"] = time.process_time() - cpu0
        out["kb_per_it"] = (rss[long] - rss[10_000]) / (long - 10_000)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("algorithm")
    parser.add_argument("iterations", type=int)
    parser.add_argument("long", type=int)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    worker = import_worker(args.root)
    out: dict[str, object] = dict(run(args.algorithm, args.iterations, args.long, args.seed))
    out["worker"] = str(Path(worker.__file__ or "").parent)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
