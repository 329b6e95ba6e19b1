"""Benchmark of the paper's experiment as ``impb reproduce`` runs it: CPU and wall seconds.

    .venv/bin/python -m bench.bench_reproduce [--seeds 5] [--iterations 25000] [--jobs 2]
        [--analyse IM-PB|all|none] [--repeat 1] [--reference [COMMIT]] [--no-split]

Runs ``worker.experiment.reproduce.reproduce`` (4 algorithms x ``--seeds`` runs of
``--iterations``, their evaluations, the policy-size analyses of 3 x 1,000,000 goals
``--analyse`` asks for, the summary, the claims and the figures) on ``--jobs`` processes into a
temporary directory, in a process of its own (``bench/reproduce_driver.py``), and prints its CPU
seconds (that process and its pool's, start-up included) and wall seconds. With
``--reference`` the same experiment at ``COMMIT`` (47337ee by default, the speed targets'
reference: a worktree under ``.bench/``, ``bench.reference_tree``) runs too, interleaved with
this tree's, ``--repeat`` times each; printed then: the medians, the ratio new/old and whether
both sides' results (final errors, curves, histograms, the claims' verdicts) are the same, bit
for bit (a digest of each).

The split (unless ``--no-split``): one run of each algorithm in a process of its own
(``bench/reproduce_split.py``), its CPU seconds in start-up, learning (the learner and the
world), evaluation, analysis and batches, and those times the experiment's runs, so that what
remains besides the learners shows. The load average is printed before and after (the machine
may be shared: CPU time is the steadier figure; a loaded machine inflates it too).
Target: <= 75 s of CPU (147.3 s at 47337ee on the developers' machine).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.reference_tree import REFERENCE, ROOT, checkout
from worker.learners.declarations import ALGORITHMS  # the same names at 47337ee

HERE = Path(__file__).resolve().parent
PARTS = ("startup", "learning", "evaluation", "analysis", "batches")
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def _json(cmd: list[str], cwd: Path) -> dict[str, float | str]:
    done = subprocess.run(cmd, stdout=subprocess.PIPE, text=True, check=True, env=ENV, cwd=cwd)
    result: dict[str, float | str] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def _experiment(root: Path, args: argparse.Namespace) -> dict[str, float | str]:
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, str(HERE / "reproduce_driver.py"), str(root), out]
        cmd += ["--seeds", str(args.seeds), "--iterations", str(args.iterations)]
        cmd += ["--jobs", str(args.jobs), "--analyse", args.analyse, "--algorithms", *ALGORITHMS]
        result = _json(cmd, root)
    if not Path(str(result["worker"])).is_relative_to(root.resolve()):
        raise RuntimeError(f"worker came from {result['worker']}, not {root}")
    return result


def _split(args: argparse.Namespace) -> None:
    print(f"split (one run of each, x {args.seeds} seeds), CPU seconds:")
    print(f"{'algorithm':<14}" + "".join(f"{p:>11}" for p in PARTS) + f"{'x seeds':>10}")
    totals = dict.fromkeys(PARTS, 0.0)
    for algorithm in ALGORITHMS:
        analysed = args.analyse == "all" or (args.analyse == "IM-PB" and algorithm == "IM-PB")
        cmd = [sys.executable, str(HERE / "reproduce_split.py"), algorithm]
        cmd += ["--iterations", str(args.iterations), "--goals", "1000000" if analysed else "0"]
        r = {k: float(v) for k, v in _json(cmd, ROOT).items()}
        for part in PARTS:
            # start-up is paid once per pool process, the rest once per run
            totals[part] += r[part] * (1 if part == "startup" else args.seeds)
        cells = "".join(f"{r[p]:>11.2f}" for p in PARTS)
        print(f"{algorithm:<14}{cells}{(r['run']) * args.seeds:>10.1f}", flush=True)
    totals["startup"] *= args.jobs / len(ALGORITHMS)  # one per pool process, not per algorithm
    cells = "".join(f"{totals[p]:>11.1f}" for p in PARTS)
    print(f"{'experiment':<14}{cells}{sum(totals.values()):>10.1f}  (estimate)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--analyse", choices=("IM-PB", "all", "none"), default="IM-PB")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--reference", nargs="?", const=REFERENCE, help="also time this commit")
    parser.add_argument("--no-split", action="store_true", help="skip the split")
    args = parser.parse_args(argv)
    sides = {"new": ROOT}
    if args.reference:
        sides = {"old": checkout(args.reference), "new": ROOT}
    load = os.getloadavg()[0]
    print(f"load average: {load:.2f} on {os.cpu_count()} cores")
    print(
        f"reproduce: {len(ALGORITHMS) * args.seeds} runs x {args.iterations:,} iterations, "
        f"analyses: {args.analyse}, {args.jobs} processes"
        + (f"; old = {args.reference}, new = this tree" if args.reference else "")
    )
    runs: dict[str, list[dict[str, float | str]]] = {side: [] for side in sides}
    for n in range(max(1, args.repeat)):
        for side in list(sides) if n % 2 == 0 else list(reversed(sides)):
            r = _experiment(sides[side], args)
            runs[side].append(r)
            print(
                f"  #{n + 1} {side} cpu {float(r['cpu']):6.1f} s, wall {float(r['wall']):6.1f} s"
                f" (load {os.getloadavg()[0]:.2f})",
                flush=True,
            )
    medians = {side: statistics.median(float(r["cpu"]) for r in runs[side]) for side in sides}
    walls = {side: statistics.median(float(r["wall"]) for r in runs[side]) for side in sides}
    for side in sides:
        print(f"{side}: median cpu {medians[side]:.1f} s, wall {walls[side]:.1f} s")
    if "old" in sides:
        same = len({r["digest"] for side in sides for r in runs[side]}) == 1
        print(f"new/old cpu {medians['new'] / medians['old']:.2f}")
        print(f"results: {'the same' if same else 'DIFFERENT'} on both sides (digest)")
    if not args.no_split:
        _split(args)
    print(f"load average: {load:.2f} before, {os.getloadavg()[0]:.2f} after")
    print(f"target <= 75 s of CPU: {'met' if medians['new'] <= 75 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
