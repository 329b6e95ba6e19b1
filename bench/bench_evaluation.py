"""Benchmark of the evaluation package at the paper's scale (25,000 iterations).

Prints the time of one evaluation (the whole memory folded at once, the worst case, and one
typical incremental step of 500 iterations' worth of outcomes) and of one policy-size analysis of
3 x 1,000,000 goals, on a synthetic memory built from a seeded generator: ~100k entries in Omega0
and proportionally fewer in the other spaces. Targets (evaluation task): <= 30 s each, goal 10 s.

    .venv/bin/python bench/bench_evaluation.py [--goals N] [--workers W] [--seed S]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from worker.evaluation.analysis import analyse
from worker.evaluation.curves import Evaluator
from worker.world.spaces import SPACES

ITERATIONS = 25_000
REACH = (1.0, 0.4, 0.2, 0.25, 0.1, 0.05)  # share of entries reaching each space (synthetic)


def synthetic_memory(
    rng: np.random.Generator, iterations: int = ITERATIONS
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Per space (outcomes, sizes): one entry per primitive prefix of each policy.

    Policies are mostly random ones (sizes 1..5) and some refined procedures (up to 10); each
    prefix's outcome is a clipped random walk in normalized units, so that outcomes are clustered
    along trajectories as a learner's are, not uniform.
    """
    policy_sizes = np.where(
        rng.random(iterations) < 0.7,
        rng.integers(1, 6, iterations),
        rng.integers(2, 11, iterations),
    )
    sizes = np.concatenate([np.arange(1, k + 1) for k in policy_sizes])
    memory = {}
    for space, share in zip(SPACES, REACH, strict=True):
        keep = rng.random(len(sizes)) < share
        m = int(keep.sum())
        start = rng.uniform(0.1, 0.9, size=(m, space.dim))
        walk = start + rng.normal(0.0, 0.08, size=(m, space.dim)) * np.sqrt(sizes[keep])[:, None]
        memory[space.index] = (space.denormalize(np.clip(walk, 0.0, 1.0)), sizes[keep])
    return memory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals", type=int, default=1_000_000)
    parser.add_argument("--workers", type=int, default=-1)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    memory = synthetic_memory(np.random.default_rng(args.seed))
    print(f"cpus: {os.cpu_count()}  load average: {os.getloadavg()[0]:.2f} (shared machine)")
    print("memory entries per space:", {SPACES[i].name: len(s) for i, (_, s) in memory.items()})

    evaluator = Evaluator(workers=1)
    start = time.perf_counter()
    for index, (outcomes, _) in memory.items():
        evaluator.add(index, outcomes)
    errors = evaluator.evaluate()
    full = time.perf_counter() - start
    print(f"evaluation, whole memory at once: {full:.3f} s  errors={np.round(errors, 4).tolist()}")

    step = 500 / ITERATIONS
    start = time.perf_counter()
    for index, (outcomes, _) in memory.items():
        evaluator.add(index, outcomes[: max(1, int(len(outcomes) * step))] + 1e-3)
    evaluator.evaluate()
    print(f"evaluation, one 500-iteration increment: {time.perf_counter() - start:.3f} s")

    start = time.perf_counter()
    result = analyse(
        memory, SPACES, 1.2, args.goals, np.random.default_rng(args.seed + 1), workers=args.workers
    )
    elapsed = time.perf_counter() - start
    print(f"analysis, 3 x {args.goals:,} goals, workers={args.workers}: {elapsed:.2f} s")
    for name, hist in result["spaces"].items():
        print(f"  {name}: counts by size {hist['counts']}")


if __name__ == "__main__":
    main()
