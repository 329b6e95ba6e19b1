"""Benchmark of checkpoints and resumes: what checkpointing costs a run, and what a resume
costs by restoring the run's state against replaying its log.

    .venv/bin/python -m bench.bench_checkpoint [--algorithms IM-PB ...] [--iterations 25000]
        [--every 2500] [--repeats 3] [--seed 0]
    .venv/bin/python -m bench.bench_checkpoint --state-size [--iterations 1000000]
        [--every 50000]

Per algorithm, in processes of their own, interleaved, ``--repeats`` times: a run of
``--iterations`` with a checkpoint at every ``--every`` iterations (the adaptive schedule's
default factor; each checkpoint's state and JSON written to files, fsynced and renamed, as
``impb run`` does), then a resume from its last checkpoint by restoring the state, and one by
replaying the log, each stopped once back at the checkpoint (reading the checkpoint, the journal
cut back to it and the state, as ``impb run --resume`` does). Each process first loads the
compiled kernels (numba's cache, as any run does first): that warm-up is printed apart and kept
out of the run's and the resumes' figures. Printed: the run's CPU time to that checkpoint, the
resume's reading of its files (checkpoint, kept log, state: what a worker downloads and parses
instead), the two resumes' CPU times from there and their ratios to it (the restore's also with
the reading), checkpointing's share of the run's CPU (the log's
running hash and every checkpoint's state, encoding and writing), the state's bytes and bytes
per iteration; medians, with the load average beside them. Times are CPU seconds
(``time.process_time``) of the process measured: the machine may be shared.

``--state-size`` (not run by ``./dev bench``: ~5 min) runs IM-PB to ``--iterations`` and prints
its state's size per iteration at every ``--every`` iterations.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from worker import checkpoint, runner  # noqa: E402
from worker.checkpoint import Checkpoint, Resume  # noqa: E402
from worker.experiment.local_resume import write_atomic  # noqa: E402
from worker.journal import Journal, cut_batches  # noqa: E402
from worker.learners.declarations import ALGORITHMS  # noqa: E402
from worker.settings import RunSettings  # noqa: E402


def settings_of(algorithm: str, iterations: int, seed: int) -> RunSettings:
    return RunSettings(
        algorithm=algorithm,
        seed=seed,
        iterations=iterations,
        evaluation={"analysis_goals": 0},
    )


# -- the measured sides, each in a process of its own -------------------------------------------


def side_run(settings: RunSettings, every: int, directory: Path) -> dict[str, Any]:
    """The run with checkpoints, its files in ``directory``; CPU seconds and what it spent."""
    spent = {"checkpoints": 0.0, "hash": 0.0}
    saving = [False]
    save, add = runner._Run.save, checkpoint.LogHash.add

    def timed_save(self: runner._Run) -> None:
        t = time.process_time()
        saving[0] = True
        try:
            save(self)
        finally:
            saving[0] = False
        spent["checkpoints"] += time.process_time() - t

    def timed_add(self: checkpoint.LogHash, outcomes: Any) -> None:
        t = time.process_time()
        add(self, outcomes)
        if not saving[0]:  # inside a checkpoint: counted with it
            spent["hash"] += time.process_time() - t

    runner._Run.save = timed_save  # type: ignore[method-assign]
    checkpoint.LogHash.add = timed_add  # type: ignore[method-assign]
    journal = Journal(directory / "episodes.journal")
    at: dict[str, Any] = {}
    warm_up = warmed()
    began = time.process_time()

    def on_checkpoint(cp: Checkpoint) -> None:
        journal.sync()
        write_atomic(directory / "state.bin", cp.state)
        write_atomic(directory / "checkpoint.json", cp.to_bytes())
        at.update(iteration=cp.iteration, cpu=time.process_time() - began, state=cp.state_bytes)
        at["count"] = at.get("count", 0) + 1

    out = runner.run(
        settings, on_batch=journal.append, checkpoint_every=every, on_checkpoint=on_checkpoint
    )
    cpu = time.process_time() - began
    journal.close()
    assert out.complete
    return {
        "cpu": cpu,
        "cpu_to_checkpoint": at["cpu"],
        "iteration": at["iteration"],
        "checkpoints": at["count"],
        "state_bytes": at["state"],
        "checkpointing": spent["checkpoints"] + spent["hash"],
        "warm_up": warm_up,
    }


def side_resume(settings: RunSettings, directory: Path, restore: bool) -> dict[str, Any]:
    """A resume from the files' checkpoint, stopped once back there: its CPU seconds."""
    warm_up = warmed()
    began = time.process_time()
    cp = Checkpoint.from_bytes((directory / "checkpoint.json").read_bytes())
    kept = cut_batches(directory / "episodes.journal", cp.iteration)  # as ``impb run --resume``
    state = (directory / "state.bin").read_bytes() if restore else None
    loaded = time.process_time() - began
    back: dict[str, float] = {}

    def on_progress(p: runner.Progress) -> None:  # the first heartbeat back at the checkpoint
        if p.iteration >= cp.iteration and "at" not in back:
            back["at"] = time.process_time() - began

    out = runner.run(
        settings,
        resume=Resume.of_batches(cp, kept, state),
        on_progress=on_progress,
        should_stop=lambda: "at" in back,
    )
    assert out.iterations_done == cp.iteration, out.iterations_done
    return {"cpu": back["at"], "load": loaded, "warm_up": warm_up}


def warmed() -> float:
    """Load the compiled kernels (numba's cache) as any process running a learner does first:
    its CPU seconds, kept out of both the run's and the resumes' figures."""
    from worker.warm import warm

    t = time.process_time()
    warm()
    return time.process_time() - t


def side(argv: list[str]) -> int:
    """``--side run|restore|replay ALGORITHM ITERATIONS SEED EVERY DIR``: one measured side."""
    role, algorithm, iterations, seed, every, directory = argv
    settings = settings_of(algorithm, int(iterations), int(seed))
    if role == "run":
        got = side_run(settings, int(every), Path(directory))
    else:
        got = side_resume(settings, Path(directory), restore=role == "restore")
    print(json.dumps(got))
    return 0


def measure(role: str, algorithm: str, args: argparse.Namespace, directory: Path) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "bench.bench_checkpoint", "--side", role, algorithm]
    cmd += [str(args.iterations), str(args.seed), str(args.every), str(directory)]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{role} {algorithm} failed:\n{done.stderr[-3000:]}")
    got: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return got


# -- the figures --------------------------------------------------------------------------------


def resumes(args: argparse.Namespace) -> None:
    load = os.getloadavg()
    print(
        f"checkpoints and resumes: {args.iterations} iterations, a checkpoint every "
        f"{args.every} (factor {checkpoint.CHECKPOINT_COST_FACTOR:g}), medians of {args.repeats}; "
        f"load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )
    print(
        f"{'algorithm':<13}{'run s':>7}{'to cp s':>8}{'cps':>4}{'ckpt %':>7}{'read s':>7}"
        f"{'restore s':>10}{'ratio':>7}{'+read':>7}{'replay s':>9}{'ratio':>6}{'state MB':>9}"
        f"{'B/it':>6}{'warm s':>7}"
    )
    for algorithm in args.algorithms:
        rows: dict[str, list[float]] = {}
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                d = Path(tmp)
                r = measure("run", algorithm, args, d)
                restored = measure("restore", algorithm, args, d)
                replayed = measure("replay", algorithm, args, d)
            to = r["cpu_to_checkpoint"]
            for key, value in (
                ("run", r["cpu"]),
                ("to", r["cpu_to_checkpoint"]),
                ("cps", r["checkpoints"]),
                ("share", 100 * r["checkpointing"] / r["cpu"]),
                ("read", restored["load"]),
                ("restore", restored["cpu"] - restored["load"]),
                (
                    "restore_ratio",
                    100 * (restored["cpu"] - restored["load"]) / r["cpu_to_checkpoint"],
                ),
                ("total_ratio", 100 * restored["cpu"] / to),
                ("replay", replayed["cpu"] - replayed["load"]),
                (
                    "replay_ratio",
                    100 * (replayed["cpu"] - replayed["load"]) / r["cpu_to_checkpoint"],
                ),
                ("state", r["state_bytes"]),
                ("per_it", r["state_bytes"] / r["iteration"]),
                ("warm", restored["warm_up"]),
            ):
                rows.setdefault(key, []).append(float(value))
        m = {k: statistics.median(v) for k, v in rows.items()}  # each column's own median
        print(
            f"{algorithm:<13}{m['run']:>7.1f}{m['to']:>8.1f}{m['cps']:>4.0f}{m['share']:>6.2f}%"
            f"{m['read']:>7.2f}{m['restore']:>10.2f}{m['restore_ratio']:>6.1f}%"
            f"{m['total_ratio']:>6.1f}%{m['replay']:>9.1f}{m['replay_ratio']:>5.0f}%"
            f"{m['state'] / 1e6:>9.1f}{m['per_it']:>6.0f}{m['warm']:>7.2f}",
            flush=True,
        )
    load = os.getloadavg()
    print(f"load after: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


def state_size(args: argparse.Namespace) -> None:
    """IM-PB's state size per iteration as it runs (one process; no world is spared)."""
    from worker.learners.factory import make_learner, make_world
    from worker.state_container import encode

    settings = settings_of("IM-PB", args.iterations, args.seed)
    learner = make_learner(settings, make_world(settings))
    load = os.getloadavg()
    print(
        f"IM-PB state size, {args.iterations} iterations, every {args.every}; "
        f"load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )
    print(f"{'iteration':>10}{'state MB':>10}{'B/it':>7}{'encode s':>10}{'run CPU s':>11}")
    began = time.process_time()
    done = 0
    while done < args.iterations:
        n = min(args.every, args.iterations - done)
        learner.run(n)
        done += n
        t = time.process_time()
        size = encode(learner.state()).size
        took = time.process_time() - t
        print(
            f"{done:>10}{size / 1e6:>10.1f}{size / done:>7.0f}{took:>10.2f}"
            f"{time.process_time() - began:>11.0f}",
            flush=True,
        )


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--side"]:
        return side(argv[1:])
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS))
    parser.add_argument("--iterations", type=int, default=None)
    parser.add_argument("--every", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--state-size", action="store_true", help="IM-PB's state size per it.")
    args = parser.parse_args(argv)
    if args.state_size:
        args.iterations = args.iterations or 1_000_000
        args.every = args.every or 50_000
        state_size(args)
    else:
        args.iterations = args.iterations or 25_000
        args.every = args.every or checkpoint.DEFAULT_CHECKPOINT_EVERY
        resumes(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
