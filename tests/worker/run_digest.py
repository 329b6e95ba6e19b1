"""Run one short learner run and print the digests of what it produced, as one JSON line.

    python -m tests.worker.run_digest --algorithm IM-PB --seed 0 --iterations 400

The cross-CPU test starts this under different CPU settings (OpenBLAS kernels, NumPy's and
glibc's SIMD dispatch, the numba target) and compares the lines; the golden-log test compares
them with the digests recorded in ``tests/worker/golden_digests.json``. It imports only
``worker``, so it runs against whichever checkout is first on ``sys.path``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from typing import Any

from worker.evaluation.config import EvaluationConfig
from worker.protocol import EpisodeBatch, RunSettings
from worker.runner import run

ANALYSIS_GOALS = 2_000  # enough to exercise the analysis, small enough for a test


def _json_digest(value: Any) -> str:
    """``json`` writes floats by ``repr``, which round-trips exactly: equal text, equal bits."""
    text = json.dumps(value, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def digests(algorithm: str, seed: int, iterations: int) -> dict[str, Any]:
    """The digests of one run's episode log, curves, analysis and regions."""
    settings = RunSettings(
        algorithm=algorithm,  # type: ignore[arg-type]
        seed=seed,
        iterations=iterations,
        evaluation=EvaluationConfig(analysis_goals=ANALYSIS_GOALS),
    )
    batches: list[EpisodeBatch] = []
    out = run(settings, on_batch=batches.append)
    return {
        "algorithm": algorithm,
        "seed": seed,
        "iterations": iterations,
        "log": EpisodeBatch.concatenate(batches).digest(),
        "curves": _json_digest(out.curves),
        "analysis": _json_digest(out.analysis),
        "regions": _json_digest(out.regions),
        "global_error": out.curves["global"][-1],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--algorithm", required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--iterations", type=int, required=True)
    args = parser.parse_args(argv)
    print(json.dumps(digests(args.algorithm, args.seed, args.iterations)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
