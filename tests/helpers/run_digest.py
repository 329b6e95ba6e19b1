"""Run one short learner run and print the digests of what it produced, as one JSON line.

    python -m tests.helpers.run_digest --algorithm IM-PB,SAGG-RIAC --seed 0 --iterations 400 \
        [--progress memory]

The cross-CPU test starts this under different CPU settings (OpenBLAS kernels, NumPy's and
glibc's SIMD dispatch, the numba target) and compares the lines; the golden-log test compares
them with the digests recorded in ``tests/worker/golden_digests.json``. It imports only
``worker``, so it runs against whichever checkout Python finds first (``PYTHONPATH``, the
working directory).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from typing import Any

from worker.learners.config import LearnerConfig
from worker.protocol import EpisodeBatch
from worker.runner import run
from worker.settings import EvaluationConfig, RunSettings

ANALYSIS_GOALS = 2_000  # enough to exercise the analysis, small enough for a test


def _json_digest(value: Any) -> str:
    """``json`` writes floats by ``repr``, which round-trips exactly: equal text, equal bits."""
    text = json.dumps(value, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def probes() -> dict[str, Any]:
    """What the libraries compute per CPU, to show that a test's CPU setting took effect:
    glibc's ``exp``/``sin`` (FMA variants or not), numpy's ``np.exp`` (AVX2 and AVX-512 loops),
    the OpenBLAS kernels and numpy's dispatch targets in use, the numba target."""
    import math

    import numpy as np

    from worker.platform_info import collect

    x = np.linspace(-20.0, 20.0, 100_001)
    libm = np.array([math.exp(v) + math.sin(v) for v in x.tolist()])
    info = collect()
    return {
        "libm": hashlib.sha256(libm.tobytes()).hexdigest(),
        "numpy_exp": hashlib.sha256(np.exp(x).tobytes()).hexdigest(),
        "openblas": info["openblas"],
        "numpy_simd": info["numpy_simd"],
        "numba_cpu": info["numba_cpu"],
    }


def digests(
    algorithm: str, seed: int, iterations: int, progress: str | None = None
) -> dict[str, Any]:
    """The digests of one run's episode log, curves, analysis and regions (the learner's
    progress measure ``progress``, or its default)."""
    learner = LearnerConfig() if progress is None else LearnerConfig(progress=progress)  # type: ignore[arg-type]
    settings = RunSettings(
        algorithm=algorithm,  # type: ignore[arg-type]
        seed=seed,
        iterations=iterations,
        learner=learner,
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
        # The reading at learner.gamma alone: the whole analysis of the runs recorded before the
        # further readings (evaluation.analysis_gammas) were added, so it kept its digest.
        "analysis_run_gamma": _json_digest(
            {k: v for k, v in out.analysis.items() if k != "readings"}
        ),
        "regions": _json_digest(out.regions),
        "global_error": out.curves["global"][-1],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--algorithm", required=True, help="comma-separated")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--iterations", type=int, required=True)
    parser.add_argument("--progress", default=None, help="the progress measure (default: its)")
    parser.add_argument("--probes", action="store_true", help="add what the CPU settings changed")
    args = parser.parse_args(argv)
    result: dict[str, Any] = {"runs": []}
    for algorithm in args.algorithm.split(","):
        result["runs"].append(digests(algorithm, args.seed, args.iterations, args.progress))
    if args.probes:
        result["probes"] = probes()
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
