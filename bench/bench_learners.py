"""Benchmark of the four learners: iterations per second, and the time of a full-length run.

    .venv/bin/python bench/bench_learners.py [--iterations 25000] [--short 2000] [--seed 0]
        [--algorithms IM-PB SAGG-RIAC ...] [--profile ALGORITHM]

Prints, per algorithm, the rate over the first ``--short`` iterations and the seconds of a
``--iterations`` run (the requirement: IM-PB and SAGG-RIAC, 25,000 iterations in <= 60 s on one
core, goal 20 s). The machine may be shared: figures are noisy, the CPU time is printed too.
``--profile`` runs one algorithm under cProfile and prints the top functions instead.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from worker.learners import ALGORITHMS, make_learner
from worker.protocol import RunSettings


def timed_run(algorithm: str, iterations: int, seed: int) -> tuple[float, float, int]:
    """Wall and CPU seconds of ``iterations`` iterations, and the entries stored."""
    learner = make_learner(RunSettings(algorithm=algorithm, seed=seed, iterations=iterations))
    wall, cpu = time.perf_counter(), time.process_time()
    learner.run(iterations)
    return time.perf_counter() - wall, time.process_time() - cpu, len(learner.memory_)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--short", type=int, default=2_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    parser.add_argument("--profile", choices=ALGORITHMS)
    args = parser.parse_args(argv)

    if args.profile:
        learner = make_learner(RunSettings(algorithm=args.profile, seed=args.seed))
        profiler = cProfile.Profile()
        profiler.runcall(learner.run, args.iterations)
        pstats.Stats(profiler).sort_stats("tottime").print_stats(25)
        return 0

    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'algorithm':<14}{'it/s (short)':>14}{'run (s)':>10}{'cpu (s)':>10}{'it/s':>8}")
    for algorithm in args.algorithms:
        wall_s, _, _ = timed_run(algorithm, args.short, args.seed)
        wall, cpu, _ = timed_run(algorithm, args.iterations, args.seed)
        print(
            f"{algorithm:<14}{args.short / wall_s:>14.0f}{wall:>10.1f}{cpu:>10.1f}"
            f"{args.iterations / wall:>8.0f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
