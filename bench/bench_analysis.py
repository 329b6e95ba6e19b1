"""The policy-size analysis (3 x 1,000,000 goals) beside the reference commit's, in one run.

    .venv/bin/python -m bench.bench_analysis [--repeat 3] [--quick] [--commit 47337ee]
        [--goals 1000000] [--seed 0] [--iterations 25000]

The analysis a run of ``impb reproduce`` makes after its last iteration (``analyse_readings``:
IM-PB's two readings, gamma 1.2 and 1, of spaces 0, 1 and 2), on a real memory: IM-PB's after
``--iterations`` (``bench.analysis_memory``, made once and cached under ``.bench/``), timed for
this working tree ("new") and for ``--commit`` ("old", a worktree under ``.bench/``:
``bench.reference_tree``), each in a process of its own (``bench/analysis_driver.py``), one core,
one thread, interleaved, ``--repeat`` times. Prints every run, the medians in CPU seconds, the
ratio new/old and whether both sides' histograms are the same (a digest of each side's output),
with the load average. ``--quick``: one repeat.

Target: new/old <= 1/3, the same histograms.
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

from bench import analysis_memory
from bench.reference_tree import REFERENCE, ROOT, checkout

DRIVER = Path(__file__).resolve().parent / "analysis_driver.py"


def _child(root: Path, memory: Path, goals: int) -> dict[str, str | float]:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    cmd = [sys.executable, str(DRIVER), str(root), str(memory), "--goals", str(goals)]
    done = subprocess.run(cmd, stdout=subprocess.PIPE, text=True, check=True, env=env, cwd=root)
    result: dict[str, str | float] = json.loads(done.stdout.strip().splitlines()[-1])
    if not Path(str(result["worker"])).is_relative_to(root.resolve()):
        raise RuntimeError(f"worker came from {result['worker']}, not {root}")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commit", default=REFERENCE)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="one repeat")
    parser.add_argument("--goals", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--iterations", type=int, default=25_000)
    args = parser.parse_args(argv)
    repeat = 1 if args.quick else max(1, args.repeat)
    sides = {"old": checkout(args.commit), "new": ROOT}
    analysis_memory.memory(args.seed, args.iterations)
    memory = analysis_memory.path(args.seed, args.iterations)
    load = os.getloadavg()[0]
    print(f"load average: {load:.2f} on {os.cpu_count()} cores; one core per run, CPU seconds")
    print(
        f"analysis of IM-PB's memory (seed {args.seed}, {args.iterations:,} iterations): "
        f"3 spaces x {args.goals:,} goals, gamma 1.2 and 1; old = {args.commit}, new = this tree"
    )
    runs: dict[str, list[dict[str, str | float]]] = {side: [] for side in sides}
    for n in range(repeat):
        for side in list(sides) if n % 2 == 0 else list(reversed(sides)):
            runs[side].append(_child(sides[side], memory, args.goals))
            print(f"  #{n + 1} {side} {float(runs[side][-1]['cpu']):6.2f} s", flush=True)
    old, new = (statistics.median(float(r["cpu"]) for r in runs[side]) for side in sides)
    same = len({r["digest"] for side in sides for r in runs[side]}) == 1
    print(f"median old {old:.2f} s, new {new:.2f} s: new/old {new / old:.2f}")
    print(f"histograms: {'the same' if same else 'DIFFERENT'} on both sides (digest)")
    print(f"load average: {load:.2f} before, {os.getloadavg()[0]:.2f} after")
    print(f"target new/old <= 1/3: {'met' if new / old <= 1 / 3 and same else 'NOT met'}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
