"""Where one run of the paper's experiment spends its CPU, in a process of its own.

    .venv/bin/python bench/reproduce_split.py ALGORITHM [--iterations 25000] [--goals 1000000]

Runs one run as ``impb reproduce``'s pool does (``worker.experiment.pool_run.run_into``: the run,
its evaluations, its analysis when ``--goals``, its result directory) and splits its CPU seconds:
``startup`` (the interpreter and the imports a pool process makes before its first run),
``evaluation`` (``Evaluator.evaluate``), ``analysis`` (``analyse_readings``), ``batches``
(records batched, ``EpisodeBatch.from_records``, and ``write_run``), and ``learning`` the rest
of the run: the learner's steps and the world's, with the first use of each compiled kernel
(numba loading it from its cache, once per process). The timers wrap those functions (the run
path itself is not changed). Prints one JSON line.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SPENT: dict[str, float] = {"evaluation": 0.0, "analysis": 0.0, "batches": 0.0}


def _timed(part: str, function: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(function)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.process_time()
        try:
            return function(*args, **kwargs)
        finally:
            SPENT[part] += time.process_time() - start

    return wrapper


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("algorithm")
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--goals", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    from worker.evaluation import analysis, curves
    from worker.experiment import pool_run, results
    from worker.protocol import EpisodeBatch
    from worker.settings import RunSettings

    startup = time.process_time()
    curves.Evaluator.evaluate = _timed("evaluation", curves.Evaluator.evaluate)  # type: ignore[method-assign]
    analysis.analyse_readings = _timed("analysis", analysis.analyse_readings)
    results.write_run = _timed("batches", results.write_run)
    batch = EpisodeBatch.from_records.__func__  # type: ignore[attr-defined]
    EpisodeBatch.from_records = classmethod(_timed("batches", batch))  # type: ignore[method-assign,assignment]
    settings = RunSettings.model_validate(
        {
            "iterations": args.iterations,
            "evaluation": {"analysis_goals": args.goals},
            "algorithm": args.algorithm,
            "seed": args.seed,
        }
    )
    with tempfile.TemporaryDirectory() as directory:
        start = time.process_time()
        pool_run.run_into(settings.model_dump_json(), directory)
        run = time.process_time() - start
    out = {"startup": startup, **SPENT, "learning": run - sum(SPENT.values()), "run": run}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
