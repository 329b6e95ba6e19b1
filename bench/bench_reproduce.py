"""Benchmark of the paper's experiment as ``impb reproduce`` runs it: wall and CPU seconds.

    .venv/bin/python -m bench.bench_reproduce [--seeds 5] [--iterations 25000] [--jobs 2]
        [--analyse IM-PB|all|none] [--out DIR]

Runs ``worker.experiment.reproduce.reproduce`` (4 algorithms x ``--seeds`` runs of
``--iterations``, their evaluations, the policy-size analyses of 3 x 1,000,000 goals
``--analyse`` asks for, the summary and the figures) on ``--jobs`` processes into a temporary
directory (or ``--out``), and prints the wall time, the CPU time of this process and its pool's
processes together, each run's seconds (the run's own clock, its analysis included) by
algorithm, and the load average before and after (the machine may be shared: CPU time is the
steadier figure).
Target: 20 runs x 25,000 iterations on 2 processes <= 100 s (goal 60 s).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from worker.experiment.reproduce import reproduce
from worker.experiment.results import run_dir
from worker.learners.declarations import ALGORITHMS


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)  # the pool, once it has shut down
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--analyse", choices=("IM-PB", "all", "none"), default="IM-PB")
    parser.add_argument("--out", help="keep the results here (default: a temporary directory)")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp)
        base = {"iterations": args.iterations, "evaluation": {"analysis_goals": 1_000_000}}
        seeds = list(range(args.seeds))
        wall, cpu = time.perf_counter(), _cpu()
        reproduce(
            out,
            base=base,
            algorithms=list(ALGORITHMS),
            seeds=seeds,
            jobs=args.jobs,
            analyse=args.analyse,
            stream=io.StringIO(),
        )
        wall, cpu = time.perf_counter() - wall, _cpu() - cpu
        print(
            f"reproduce: {len(ALGORITHMS) * args.seeds} runs x {args.iterations} iterations, "
            f"analyses: {args.analyse}, {args.jobs} processes ({os.cpu_count()} cores)"
        )
        for algorithm in ALGORITHMS:
            seconds = [
                json.loads((run_dir(out, algorithm, s) / "status.json").read_text())["seconds"]
                for s in seeds
            ]
            listed = ", ".join(f"{x:.1f}" for x in seconds)
            print(f"  {algorithm:<13} run seconds (wall, each): {listed}")
    print(f"wall {wall:.1f} s, cpu {cpu:.1f} s (all processes)")
    print(f"load average: {load:.2f} before, {os.getloadavg()[0]:.2f} after")
    print(f"target <= 100 s wall: {'met' if wall <= 100 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
