"""The paper's experiment (``impb reproduce``) timed in CPU seconds, for a tree given on the
command line.

    python bench/reproduce_driver.py ROOT OUT [--seeds 5] [--iterations 25000] [--jobs 2]
        [--analyse IM-PB] --algorithms IM-PB SAGG-RIAC ...

Imports ``worker`` from ``ROOT`` (this worktree or a reference commit's:
``bench.reference_tree``; the pool's spawned processes inherit that ``sys.path``) and runs its
``reproduce`` into ``OUT``: 4 algorithms x ``--seeds`` runs, their evaluations and analyses, the
summary, the claims and the figures. Prints one JSON line: ``cpu`` (this process and its pool's,
interpreter start-up and imports included, measured from the children's rusage once the pool
has shut down), ``wall``, ``worker`` (where it came from) and ``digest``, a SHA-256 of the
results (final errors, curves, histograms and the claims' verdicts: what must not change).
"""

from __future__ import annotations

import argparse
import hashlib
import io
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


RESULTS = ("final", "curves", "analysis")  # the summary's results (not its timings)


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def digest(summary: dict[str, object]) -> str:
    """SHA-256 of the summary's results, which the experiment must reproduce exactly, and of
    each claim's verdict (the claims' wording and details grew since 47337ee: not results)."""
    results: dict[str, object] = {key: summary.get(key) for key in RESULTS}
    claims = summary.get("claims") or []
    results["verdicts"] = [(c["claim"], c["holds"]) for c in claims]
    return hashlib.sha256(json.dumps(results, sort_keys=True).encode()).hexdigest()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--analyse", choices=("IM-PB", "all", "none"), default="IM-PB")
    parser.add_argument("--algorithms", nargs="+", required=True)
    args = parser.parse_args(argv)
    wall = time.perf_counter()
    # Imported here, not at the top: a spawned pool process runs this module's top again, with
    # the tree under test first on its path, whose ``bench`` may have no such module.
    from bench.reference_tree import import_worker

    worker = import_worker(args.root)
    from worker.experiment.reproduce import reproduce

    summary = reproduce(
        args.out,
        base={"iterations": args.iterations, "evaluation": {"analysis_goals": 1_000_000}},
        algorithms=args.algorithms,
        seeds=list(range(args.seeds)),
        jobs=args.jobs,
        analyse=args.analyse,
        stream=io.StringIO(),
    )
    out = {
        "cpu": _cpu(),
        "wall": time.perf_counter() - wall,
        "digest": digest(summary),
        "worker": str(Path(worker.__file__ or "").parent),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
