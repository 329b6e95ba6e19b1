"""Primitives per second of the arm world, executing random complex policies one at a time.

This is how a learner uses the world (one policy per iteration), so per-call overhead counts.
Target: at least 10,000 primitives/s on one core (goal 30,000).

    .venv/bin/python -m bench.bench_world [--policies N] [--seed S]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from worker.world import World


def measure(policies: int, seed: int, max_size: int = 5) -> tuple[float, float]:
    """Return (primitives per second, share of policies touching an object)."""
    rng = np.random.default_rng(seed)
    batch = [rng.uniform(-1, 1, (rng.integers(1, max_size + 1), 13)) for _ in range(policies)]
    world = World()
    world.execute(batch[0])  # build the cached constants outside the timing
    primitives = sum(len(p) for p in batch)
    touched = 0
    start = time.perf_counter()
    for p in batch:
        touched += bool(world.execute(p).reached[-1, 1:].any())
    elapsed = time.perf_counter() - start
    return primitives / elapsed, touched / policies


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    best = 0.0
    for _ in range(3):
        rate, touched = measure(args.policies, args.seed)
        best = max(best, rate)
    print(f"world: random policies of size 1..5, {args.policies} per trial, best of 3")
    print(f"world: {best:,.0f} primitives/s  (target >= 10,000, goal 30,000)")
    print(f"world: {touched:.1%} of the policies reached an object space")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
