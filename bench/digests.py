"""Digests of short runs of the four learners: a change meant to be only faster must leave them all.

    .venv/bin/python -m bench.digests [--iterations 3000] [--seeds 0 1] [--out FILE]
        [--check FILE]

For each algorithm and seed it runs ``worker.runner.run`` (evaluations on the default schedule,
the analysis with ``--analysis-goals`` goals) and prints one SHA-256 per product: the episode log
(the bytes of the concatenated ``EpisodeBatch``), the curves, the analysis, the regions, and the
answers of the episodic memory's queries (``best`` with and without a size cap, ``knn``,
``nearest_distance``, ``distances``, ``nearest_many``, ``best_many``) at a fixed set of goals
drawn from a generator of their own. ``--out`` writes them as JSON; ``--check`` compares with
such a file and exits 1 on any difference. It is a tool for speed work, not a test: the golden
and determinism tests under ``tests/`` are the guarantees.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from worker.learners.declarations import ALGORITHMS
from worker.learners.memory import EpisodicMemory
from worker.protocol import EpisodeBatch
from worker.settings import EvaluationConfig, RunSettings


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _json_sha(obj: Any) -> str:
    return _sha(json.dumps(obj, sort_keys=True).encode())


def query_digest(memory: EpisodicMemory, seed: int) -> str:
    """Every read query of the memory at goals of a generator of its own."""
    rng = np.random.default_rng([seed, 0xD16E5])
    h = hashlib.sha256()
    for i in memory.reached_spaces():
        metric = memory.metric(i)
        goals = metric.denormalize(rng.random((64, metric.dim)) * 1.2 - 0.1)
        for goal in goals:
            for cap in (None, 2, 5):
                b = memory.best(i, goal, max_size=cap)
                h.update(repr(None if b is None else b._asdict()).encode())
            h.update(repr(memory.nearest_distance(i, goal)).encode())
            for size in (1, 2, 3):
                d, pos = memory.knn(i, goal, 10, size)
                h.update(d.tobytes() + pos.tobytes())
        d, j = memory.nearest_many(i, goals)
        h.update(d.tobytes() + j.tobytes())
        p, j = memory.best_many(i, goals)
        h.update(p.tobytes() + j.tobytes())
        spaces = [i, *memory.reached_spaces()]
        points = [
            goals[0],
            *(memory.metric(k).denormalize(rng.random(memory.metric(k).dim)) for k in spaces[1:]),
        ]
        h.update(memory.distances(spaces, points).tobytes())
    return h.hexdigest()


def digests(algorithm: str, seed: int, iterations: int, analysis_goals: int) -> dict[str, str]:
    from worker.learners.factory import make_learner
    from worker.runner import run
    from worker.world import World

    settings = RunSettings(
        algorithm=algorithm,
        seed=seed,
        iterations=iterations,
        evaluation=EvaluationConfig(analysis_goals=analysis_goals),
    )
    batches: list[EpisodeBatch] = []
    output = run(settings, on_batch=batches.append)
    log = EpisodeBatch.concatenate(batches)
    # The runner does not hand its learner out: replay the run (same seed, same records) for
    # the memory's queries, and check on the way that the replay's log is the run's.
    learner = make_learner(settings, World(settings.world))
    replay = EpisodeBatch.from_records(learner.run(iterations))
    assert replay.to_bytes() == log.to_bytes(), "a replay of the same seed gave another log"
    return {
        "log": _sha(log.to_bytes()),
        "curves": _json_sha(output.curves),
        "analysis": _json_sha(output.analysis),
        "regions": _json_sha(output.regions),
        "queries": query_digest(learner.memory_, seed),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--analysis-goals", type=int, default=200_000)
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    parser.add_argument("--out", type=Path)
    parser.add_argument("--check", type=Path)
    args = parser.parse_args(argv)
    found: dict[str, dict[str, str]] = {}
    for algorithm in args.algorithms:
        for seed in args.seeds:
            key = f"{algorithm}/{seed}"
            found[key] = digests(algorithm, seed, args.iterations, args.analysis_goals)
            print(key, " ".join(f"{k}={v[:12]}" for k, v in found[key].items()), flush=True)
    if args.out:
        args.out.write_text(json.dumps(found, indent=1, sort_keys=True) + "\n")
    if args.check:
        want = json.loads(args.check.read_text())
        bad = [
            f"{key} {k}"
            for key, d in found.items()
            for k, v in d.items()
            if want.get(key, {}).get(k) != v
        ]
        print("identical" if not bad else "DIFFERENT: " + ", ".join(bad))
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
