"""Benchmark of checkpoints: their overhead on a run, and the replay rate of a resume.

    .venv/bin/python bench/bench_checkpoint.py [--algorithm IM-PB] [--iterations 25000]
        [--every 2500] [--seed 0]

Runs the algorithm once with checkpoints every ``--every`` iterations, each written to a file
and fsynced as ``impb run`` does, and accounts for what checkpointing adds: the running hash of
the log (every iteration) and the making and writing of each checkpoint, against the run's CPU
time. Then resumes the run from its last checkpoint, replaying the log (no world execution),
and prints the replay rate beside the run's rate. The machine may be shared: CPU times are
printed beside wall times.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from worker import checkpoint, runner
from worker.checkpoint import Checkpoint, Resume
from worker.experiment.local_resume import write_atomic
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algorithm", default="IM-PB")
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--every", type=int, default=checkpoint.DEFAULT_CHECKPOINT_EVERY)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    settings = RunSettings(
        algorithm=args.algorithm,
        seed=args.seed,
        iterations=args.iterations,
        evaluation={"analysis_goals": 0},
    )
    spent = {"hash": 0.0, "checkpoint": 0.0}
    add = checkpoint.LogHash.add

    def timed_add(self: checkpoint.LogHash, outcomes: np.ndarray) -> None:
        t = time.process_time()
        add(self, outcomes)
        spent["hash"] += time.process_time() - t

    checkpoint.LogHash.add = timed_add  # type: ignore[method-assign]
    make = runner.make_checkpoint

    def timed_make(*a, **k):  # type: ignore[no-untyped-def]
        t = time.process_time()
        cp = make(*a, **k)
        spent["checkpoint"] += time.process_time() - t
        return cp

    runner.make_checkpoint = timed_make  # type: ignore[assignment]
    saved: list[Checkpoint] = []
    batches: list[EpisodeBatch] = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "checkpoint.json"
        sizes: list[int] = []

        def on_checkpoint(cp: Checkpoint) -> None:
            t = time.process_time()
            data = cp.to_bytes()
            write_atomic(path, data)
            sizes.append(len(data))
            spent["checkpoint"] += time.process_time() - t
            saved.append(cp)

        wall, cpu = time.perf_counter(), time.process_time()
        out = runner.run(
            settings,
            on_batch=batches.append,
            checkpoint_every=args.every,
            on_checkpoint=on_checkpoint,
        )
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    checkpoint.LogHash.add = add  # type: ignore[method-assign]
    assert out.complete
    added = spent["hash"] + spent["checkpoint"]
    print(
        f"{args.algorithm} {args.iterations} iterations: {wall:.1f} s wall, {cpu:.1f} s CPU "
        f"({args.iterations / cpu:.0f} it/s CPU); {len(saved)} checkpoints of "
        f"{max(sizes) / 1024:.1f} kB at most"
    )
    print(
        f"checkpointing added {added:.3f} s CPU = {100 * added / cpu:.2f} % "
        f"(log hash {spent['hash']:.3f} s, {len(saved)} checkpoints {spent['checkpoint']:.3f} s)"
    )

    last = saved[-1]
    records = EpisodeBatch.concatenate(batches).records()[: last.iteration]
    stop = {"now": False}

    def on_progress(p: runner.Progress) -> None:
        stop["now"] = p.iteration >= last.iteration

    wall, cpu = time.perf_counter(), time.process_time()
    runner.run(
        settings,
        resume=Resume(last, records),
        on_progress=on_progress,
        should_stop=lambda: stop["now"],
    )
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(
        f"replay of {last.iteration} records: {wall:.1f} s wall, {cpu:.1f} s CPU = "
        f"{last.iteration / cpu:.0f} it/s CPU, {cpu and (args.iterations / out.seconds):.0f} "
        "it/s wall for the run itself"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
