"""impb-lab's SAGG-RIAC against explauto 1.4.0's, CPU seconds, in one run.

    .venv/bin/python -m bench.bench_explauto [--iterations 25000] [--repeat 3] [--quick]

explauto (the Flowers lab's goal-babbling library) is a reference to measure against, never a
dependency: it is installed apart, in a venv of its own under the git-ignored ``.bench/`` made on
first use (``bench.explauto_env``: about a minute, PyPI must be reachable), and runs there
(``bench/explauto_driver.py``: its ``tree`` interest model, exact nearest-neighbour inverse
model, 7-joint ``simple_arm``, which is cheaper per iteration than our arm world). Ours runs
through the same driver as ``bench.bench_reference`` (``bench/learner_driver.py``). Each run is
a process of its own on one core (``OMP_NUM_THREADS=1``), the two interleaved (the side that goes
first alternating), ``--repeat`` runs each; printed: every run, the medians, the ratio
explauto / ours, and the load average. ``--quick``: one repeat.

Target: explauto / ours >= 6 (3.4-3.9 at 47337ee).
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

from bench import explauto_env
from bench.reference_tree import ROOT

HERE = Path(__file__).resolve().parent
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def _cpu(cmd: list[str]) -> float:
    done = subprocess.run(cmd, stdout=subprocess.PIPE, text=True, check=True, env=ENV, cwd=ROOT)
    return float(json.loads(done.stdout.strip().splitlines()[-1])["cpu"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="one repeat")
    args = parser.parse_args(argv)
    repeat = 1 if args.quick else max(1, args.repeat)
    try:
        peer = str(explauto_env.python())
    except (OSError, subprocess.CalledProcessError) as error:
        # A peer that cannot be installed here (no PyPI, no compiler) is reported, and the
        # other benchmarks of `./dev bench` still run.
        print(f"explauto not measured: its venv could not be made ({error})")
        return 0
    sides = {
        # explauto's modules warn of Python 3.8's literal comparisons: not ours to fix
        "explauto": [peer, "-W", "ignore::SyntaxWarning", str(HERE / "explauto_driver.py")],
        "impb-lab": [sys.executable, str(HERE / "learner_driver.py"), str(ROOT), "SAGG-RIAC"],
    }
    _cpu([*sides["impb-lab"], "2000", "0"])  # untimed: numba's cache filled before timing
    load = os.getloadavg()[0]
    print(f"load average: {load:.2f} on {os.cpu_count()} cores; one core per run, CPU seconds")
    print(f"SAGG-RIAC, {args.iterations:,} iterations")
    seconds: dict[str, list[float]] = {side: [] for side in sides}
    for n in range(repeat):
        order = list(sides) if n % 2 == 0 else list(reversed(sides))
        for side in order:
            tail = [str(args.iterations)] + (["0"] if side == "impb-lab" else [])
            seconds[side].append(_cpu(sides[side] + tail))
            print(f"  #{n + 1} {side:<9} {seconds[side][-1]:6.2f} s", flush=True)
    peer_s, ours = (statistics.median(seconds[s]) for s in sides)
    print(
        f"median explauto {peer_s:.2f} s, impb-lab {ours:.2f} s:"
        f" explauto / ours {peer_s / ours:.2f}"
    )
    print(f"load average: {load:.2f} before, {os.getloadavg()[0]:.2f} after")
    print(f"target explauto / ours >= 6: {'met' if peer_s / ours >= 6 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
