"""One policy-size analysis timed in CPU seconds, for a tree given on the command line.

    python bench/analysis_driver.py ROOT MEMORY.npz [--goals 1000000]

Imports ``worker`` from ``ROOT`` (this worktree or a reference commit's:
``bench.reference_tree``) and runs its ``analyse_readings`` as a run does (IM-PB's default
readings, gamma 1.2 and 1, on spaces 0, 1, 2, sizes up to 10, one thread) on the memory saved by
``bench.analysis_memory``, after a small untimed analysis that loads the compiled kernels.
Prints one JSON line: ``cpu``, ``worker`` (where it came from) and ``digest``, a SHA-256 of the
histograms, which must be the same on both sides.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from pathlib import Path

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
# Appended, not first: the tree under test is put first by import_worker, and a spawned pool
# process, which runs this module again as its main, must keep finding that tree's ``worker``.
if str(Path(__file__).resolve().parents[1]) not in sys.path:
    sys.path.append(str(Path(__file__).resolve().parents[1]))

import numpy as np

from bench.analysis_memory import load
from bench.reference_tree import import_worker

GAMMAS = (1.2, 1.0)  # IM-PB's learner.gamma and evaluation.analysis_gammas, by default
STREAM = 0xA11A  # the goals' generator: any fixed seed, the same on both sides


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("memory", type=Path)
    parser.add_argument("--goals", type=int, default=1_000_000)
    args = parser.parse_args(argv)
    worker = import_worker(args.root)
    from worker.evaluation.analysis import analyse_readings
    from worker.world.spaces import SPACES

    memory = load(args.memory)

    def analyse(goals: int) -> list[dict[str, object]]:
        rng = np.random.default_rng([0, STREAM])
        return analyse_readings(memory, SPACES, GAMMAS, goals, rng, max_size=10, workers=1)

    analyse(1000)  # untimed: the kernels loaded from numba's cache (or compiled into it)
    cpu0 = time.process_time()
    readings = analyse(args.goals)
    cpu = time.process_time() - cpu0
    digest = hashlib.sha256(json.dumps(readings, sort_keys=True).encode()).hexdigest()
    out = {"cpu": cpu, "digest": digest, "worker": str(Path(worker.__file__ or "").parent)}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
