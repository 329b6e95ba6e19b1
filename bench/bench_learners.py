"""Benchmark of the four learners: run time, cost per iteration as the memory grows, max RSS.

    .venv/bin/python -m bench.bench_learners [--iterations 25000] [--long 100000] [--seed 0]
        [--algorithms IM-PB SAGG-RIAC ...] [--profile ALGORITHM] [--progress memory]
    .venv/bin/python -m bench.bench_learners --million   # IM-PB, 1,000,000 iterations (~10 min)
    .venv/bin/python -m bench.bench_learners --repeat 3  # each run, then the median of each column

Each algorithm runs in a process of its own (so that its max RSS is its own), one core, stepping
as a worker does: records gathered in batches of 500 and dropped once batched (a worker uploads
them). Printed per algorithm:

- ``cpu``/``wall``: seconds of the first ``--iterations`` iterations (CPU time: the machine may
  be shared, and other processes' load inflates wall time far more than CPU time);
- ``ms/it @10k`` and ``@long``: CPU milliseconds per iteration around iteration 10,000 and over
  the last 2,000 of ``--long`` (``--long 0``: not run), and their ratio;
- ``RSS``: max RSS (MB) at 10,000 and at ``--long`` iterations, and the growth per iteration
  between them (KB), the memory a longer run needs per iteration; ``now MB`` the resident size at
  the end (max RSS minus it: the peak of a buffer's or a tree's reallocation).

Then, with both among the algorithms, IM-PB's CPU time over RandomPolicy's (the median's with
``--repeat``): what the learner costs beside executing and storing policies.

``--million`` is ``--algorithms IM-PB --long 1000000``, printing CPU time and RSS every 100,000
iterations on the way (target: max RSS <= 2 GB, goal 1 GB).

Targets: IM-PB 25,000 iterations <= 10 s (goal 5 s), SAGG-RIAC <= 8 s (goal 4 s),
IM-PB 100,000 <= 45 s with the cost per iteration at 100k <= 1.5 x that at 10k, growth <= 1.5 KB
an iteration (goal 0.8). ``--profile`` runs one algorithm for ``--iterations`` under cProfile
(CPU-time clock) and prints the top functions instead.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from worker.learners import make_learner
from worker.learners.config import PROGRESS_MEASURES, LearnerConfig
from worker.learners.declarations import ALGORITHMS
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings

WINDOW = 2_000  # iterations over which a cost per iteration is measured


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KB


def _rss_now_mb() -> float:
    """The resident size now (Linux's /proc; the max RSS where there is none)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return _rss_mb()


def _settings(algorithm: str, seed: int, iterations: int, progress: str | None) -> RunSettings:
    learner = LearnerConfig() if progress is None else LearnerConfig(progress=progress)  # type: ignore[arg-type]
    return RunSettings(algorithm=algorithm, seed=seed, iterations=iterations, learner=learner)  # type: ignore[arg-type]


def child(
    algorithm: str,
    iterations: int,
    long: int,
    seed: int,
    progress: str | None = None,
    verbose: bool = False,
) -> dict[str, float]:
    """One algorithm, in this process: CPU time at every 1,000 iterations, RSS at 10k/long."""
    total = max(iterations, long)
    learner = make_learner(_settings(algorithm, seed, total, progress))
    learner.step()  # compiled kernels loaded, first allocations made
    marks: dict[int, float] = {}
    rss: dict[int, float] = {}
    pending = []
    wall0, cpu0 = time.perf_counter(), time.process_time()
    out: dict[str, float] = {"rss_start": _rss_mb()}
    for it in range(1, total + 1):
        pending.append(learner.step())
        if len(pending) == 500:
            EpisodeBatch.from_records(pending)
            pending = []
        if it % 1000 == 0:
            marks[it] = time.process_time() - cpu0
        if it == iterations:
            out["wall"] = time.perf_counter() - wall0
            out["cpu"] = time.process_time() - cpu0
        if it in (10_000, long):
            rss[it] = _rss_mb()
        if verbose and it % 100_000 == 0:
            print(
                f"  {it:>9,} iterations: {marks[it]:7.1f} s CPU, max RSS {_rss_mb():6.0f} MB,"
                f" now {_rss_now_mb():6.0f} MB",
                file=sys.stderr,
                flush=True,
            )
    if total >= 12_000:
        out["ms_10k"] = (marks[11_000] - marks[9_000]) / WINDOW * 1e3
    if long >= 12_000:
        out["ms_long"] = (marks[long] - marks[long - WINDOW]) / WINDOW * 1e3
        out["cpu_long"] = marks[long]
        out["rss_10k"], out["rss_long"] = rss[10_000], rss[long]
        out["kb_per_it"] = (rss[long] - rss[10_000]) * 1024 / (long - 10_000)
    out["rss_max"] = _rss_mb()
    out["rss_now"] = _rss_now_mb()
    return out


def _row(label: str, r: dict[str, float]) -> None:
    def f(key: str, fmt: str) -> str:
        return format(r[key], fmt) if key in r else "-"

    print(
        f"{label:<15}{f('cpu', '.1f'):>7}{f('wall', '.1f'):>7}{f('ms_10k', '.3f'):>10}"
        f"{f('ms_long', '.3f'):>7}{f('ratio', '.2f'):>6}{f('cpu_long', '.1f'):>9}"
        f"{f('rss_10k', '.0f'):>8}{f('rss_long', '.0f'):>7}{f('kb_per_it', '.2f'):>7}"
        f"{f('rss_max', '.0f'):>7}{f('rss_now', '.0f'):>7}",
        flush=True,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--long", type=int, default=100_000, help="0: no long run")
    parser.add_argument("--long-algorithms", nargs="+", default=["IM-PB"], choices=ALGORITHMS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    parser.add_argument("--profile", choices=ALGORITHMS)
    parser.add_argument(
        "--progress", choices=PROGRESS_MEASURES, help="the interest model's (default: its)"
    )
    parser.add_argument("--million", action="store_true", help="IM-PB, 1,000,000 iterations")
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="runs per algorithm; with more than one, each run's row and then their median",
    )
    parser.add_argument("--child", nargs=3, metavar=("ALGORITHM", "ITERATIONS", "LONG"))
    args = parser.parse_args(argv)

    if args.child:
        algorithm, iterations, long = args.child[0], int(args.child[1]), int(args.child[2])
        print(
            json.dumps(
                child(
                    algorithm, iterations, long, args.seed, args.progress, verbose=long >= 200_000
                )
            )
        )
        return 0
    if args.million:
        args.algorithms, args.long, args.long_algorithms = ["IM-PB"], 1_000_000, ["IM-PB"]
    if args.profile:
        learner = make_learner(_settings(args.profile, args.seed, 25_000, args.progress))
        learner.step()
        profiler = cProfile.Profile(time.process_time)
        profiler.runcall(learner.run, args.iterations)
        pstats.Stats(profiler).sort_stats("tottime").print_stats(30)
        return 0

    measure = args.progress or LearnerConfig().progress
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores", flush=True)
    print(f"progress measure: {measure}", flush=True)
    head = f"{'algorithm':<15}{'cpu':>7}{'wall':>7}{'ms/it@10k':>10}{'@long':>7}{'ratio':>6}"
    print(
        head + f"{'cpu long':>9}{'RSS 10k':>8}{'long':>7}{'KB/it':>7}{'max MB':>7}{'now MB':>7}",
        flush=True,
    )
    medians: dict[str, float] = {}  # CPU s of the first --iterations, per algorithm
    for algorithm in args.algorithms:
        long = args.long if algorithm in args.long_algorithms else 0
        cmd = [sys.executable, "-m", "bench.bench_learners", "--seed", str(args.seed)]
        cmd += ["--child", algorithm, str(args.iterations), str(long)]
        cmd += ["--progress", measure]
        root = Path(__file__).resolve().parents[1]
        runs = []
        for n in range(max(1, args.repeat)):
            done = subprocess.run(cmd, stdout=subprocess.PIPE, text=True, check=True, cwd=root)
            r = json.loads(done.stdout.strip().splitlines()[-1])
            if "ms_long" in r:
                r["ratio"] = r["ms_long"] / r["ms_10k"]
            runs.append(r)
            _row(algorithm if args.repeat <= 1 else f"{algorithm} #{n + 1}", r)
        if len(runs) > 1:
            # The machine's speed varies from run to run (a shared host): the median of each
            # column is the figure to quote, the rows above its spread.
            _row(f"{algorithm} med", {k: statistics.median(r[k] for r in runs) for k in runs[0]})
        medians[algorithm] = statistics.median(r["cpu"] for r in runs)
    if "IM-PB" in medians and "RandomPolicy" in medians:
        # What the learner adds to executing policies and storing them (the aim: 2).
        print(f"IM-PB / RandomPolicy CPU: {medians['IM-PB'] / medians['RandomPolicy']:.2f}")
    print(f"load average: {os.getloadavg()[0]:.2f} (after)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
