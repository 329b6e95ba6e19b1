"""The four learners timed side by side with a reference commit's, in one run.

    .venv/bin/python -m bench.bench_reference [--repeat 3] [--quick] [--commit 47337ee]
        [--iterations 25000] [--long 100000] [--algorithms IM-PB SAGG-RIAC ...]

Times each learner at ``--iterations`` (IM-PB also to ``--long``) for this working tree ("new")
and for ``--commit`` ("old", a git worktree ``.bench/ref-<commit>`` made on first use and
reused: ``bench.reference_tree``), with the same stepping code on both sides
(``bench/learner_driver.py``). Each (side, algorithm) runs in a process of its own, one core,
and the runs are interleaved (every repeat runs each algorithm on both sides, the side that goes
first alternating), so that a change in the machine's load falls on both sides alike; the
figures are CPU seconds, the median of ``--repeat`` runs. Printed: each side's seconds per
algorithm, the ratio new/old, IM-PB / RandomPolicy on each side, and IM-PB's growth of max RSS
per iteration from 10,000 to ``--long`` iterations; the load average before and after.
``--quick``: one repeat (a look, not a figure to quote). Default: about 3 x 70 s of CPU.

Targets: IM-PB new/old <= 0.5 at 25,000 and at 100,000; SAGG-RIAC and Random-PB
<= 0.6; IM-PB / RandomPolicy 2 (3.7 at the reference); growth <= 0.8 KB an iteration.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.reference_tree import REFERENCE, ROOT, checkout
from worker.learners.declarations import ALGORITHMS  # the same names at 47337ee

DRIVER = Path(__file__).resolve().parent / "learner_driver.py"
PRIME = 2_000  # iterations of an untimed first run per side: numba compiles into its cache


def _child(root: Path, algorithm: str, iterations: int, long: int) -> dict[str, float | str]:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    cmd = [sys.executable, str(DRIVER), str(root), algorithm, str(iterations), str(long)]
    done = subprocess.run(cmd, stdout=subprocess.PIPE, text=True, check=True, env=env, cwd=root)
    result: dict[str, float | str] = json.loads(done.stdout.strip().splitlines()[-1])
    if not Path(str(result["worker"])).is_relative_to(root.resolve()):
        raise RuntimeError(f"{algorithm}: worker came from {result['worker']}, not {root}")
    return result


def _median(runs: list[dict[str, float | str]], key: str) -> float | None:
    values = [float(r[key]) for r in runs if key in r]
    return statistics.median(values) if values else None


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "-" if x is None else format(x, spec)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commit", default=REFERENCE)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="one repeat")
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--long", type=int, default=100_000, help="IM-PB's long run; 0: none")
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    args = parser.parse_args(argv)
    repeat = 1 if args.quick else max(1, args.repeat)
    sides = {"old": checkout(args.commit), "new": ROOT}
    for root in sides.values():  # untimed: compiled kernels cached in each tree before timing
        for algorithm in args.algorithms:
            _child(root, algorithm, PRIME, 0)

    load = os.getloadavg()[0]
    print(f"load average: {load:.2f} on {os.cpu_count()} cores; one core per run, CPU seconds")
    print(f"old = {args.commit} ({sides['old']}), new = this working tree ({ROOT})")
    runs: dict[tuple[str, str], list[dict[str, float | str]]] = {}
    for n in range(repeat):
        order = ("old", "new") if n % 2 == 0 else ("new", "old")
        for algorithm in args.algorithms:
            long = args.long if algorithm == "IM-PB" else 0
            for side in order:
                r = _child(sides[side], algorithm, args.iterations, long)
                runs.setdefault((side, algorithm), []).append(r)
                print(
                    f"  #{n + 1} {side} {algorithm:<13} {float(r['cpu']):6.2f} s"
                    + (f"  {long:,}: {float(r['cpu_long']):6.2f} s" if "cpu_long" in r else ""),
                    flush=True,
                )

    print(f"\nmedians of {repeat}, CPU seconds ({args.iterations:,} iterations)")
    print(f"{'algorithm':<22}{'old':>8}{'new':>8}{'new/old':>9}")
    med: dict[tuple[str, str], float | None] = {}
    rows = [(a, "cpu", f"{a}") for a in args.algorithms]
    if "IM-PB" in args.algorithms and args.long >= 12_000:
        rows.append(("IM-PB", "cpu_long", f"IM-PB {args.long:,}"))
        rows.append(("IM-PB", "kb_per_it", "IM-PB KB/it 10k-long"))
    for algorithm, key, label in rows:
        old = _median(runs[("old", algorithm)], key)
        new = _median(runs[("new", algorithm)], key)
        med[("old", label)], med[("new", label)] = old, new
        ratio = new / old if old and new is not None else None
        print(f"{label:<22}{_fmt(old):>8}{_fmt(new):>8}{_fmt(ratio):>9}")
    if {"IM-PB", "RandomPolicy"} <= set(args.algorithms):
        for side in sides:
            impb, rp = med[(side, "IM-PB")], med[(side, "RandomPolicy")]
            ratio = impb / rp if impb is not None and rp else None
            print(f"IM-PB / RandomPolicy, {side}: {_fmt(ratio)}")
    print(f"load average: {load:.2f} before, {os.getloadavg()[0]:.2f} after")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
