"""A stand-in for ``worker.runner.run`` built on the real world: seeded random policies, executed.

Same signature and callbacks as the runner, so the worker loop, the storage and the API can be
measured and tested on genuine episode records before (and independently of) the learners. The
"curves" are a deterministic statistic of the outcomes at the evaluation schedule. ``delay``
(seconds per iteration, or ``$IMPB_SYNTHETIC_DELAY``) makes runs slow enough to cancel.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from worker.protocol import EpisodeBatch, EpisodeRecord
from worker.runner import Progress, RunOutput
from worker.settings import RunSettings
from worker.world.spaces import SPACES
from worker.world.world import World


def records(settings: RunSettings, start: int, stop: int) -> list[EpisodeRecord]:
    """The synthetic run's records after ``start`` iterations, up to ``stop`` iterations done:
    iterations ``start + 1..stop`` (numbered from 1, each from its own seed)."""
    world = World(settings.world)
    width = settings.world.primitive_size
    out = []
    for it in range(start, stop):
        rng = np.random.default_rng([settings.seed, it])
        n = int(rng.integers(1, settings.learner.max_random_size + 1))
        policy = rng.uniform(-1, 1, size=(n, width))
        ex = world.execute(policy)
        out.append(
            EpisodeRecord(
                iteration=it + 1,
                strategy="random",
                mode=None,
                goal_space=None,
                goal=None,
                exploration="random",
                procedure=None,
                policy=policy,
                outcomes=ex.outcomes,
            )
        )
    return out


def run(
    settings: RunSettings,
    *,
    on_batch: Callable[[EpisodeBatch], None] | None = None,
    on_progress: Callable[[Progress], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    batch_size: int = 500,
    delay: float | None = None,
) -> RunOutput:
    delay = float(os.environ.get("IMPB_SYNTHETIC_DELAY", "0")) if delay is None else delay
    t0 = time.perf_counter()
    schedule = settings.evaluation.schedule(settings.iterations)
    points: list[int] = []
    spaces: dict[str, list[float | None]] = {s.name: [] for s in SPACES}
    glob: list[float | None] = []
    reached = np.zeros(len(SPACES))
    done = 0
    pending: list[EpisodeRecord] = []

    def evaluate(it: int) -> None:
        points.append(it)
        for i, s in enumerate(SPACES):
            spaces[s.name].append(float(1.0 / (1.0 + reached[i])))
        glob.append(float(np.mean([v[-1] for v in spaces.values()])))

    for it in range(settings.iterations):
        if should_stop is not None and should_stop():
            break
        if it in schedule:
            evaluate(it)
        rec = records(settings, it, it + 1)[0]
        reached += ~np.isnan(rec.outcomes[:, [s.offset for s in SPACES]]).all(0)
        pending.append(rec)
        done = it + 1
        if delay:
            time.sleep(delay)
        if len(pending) >= batch_size:
            if on_batch is not None:
                on_batch(EpisodeBatch.from_records(pending))
            pending = []
            if on_progress is not None:
                elapsed = time.perf_counter() - t0
                on_progress(
                    Progress(
                        done, settings.iterations, done / elapsed, None, glob[-1] if glob else None
                    )
                )
    if pending and on_batch is not None:
        on_batch(EpisodeBatch.from_records(pending))
    complete = done == settings.iterations
    if complete and settings.iterations in schedule:
        evaluate(settings.iterations)
    sizes = list(range(1, settings.learner.max_random_size + 1))
    counts = [settings.seed % 3 + k for k in sizes]
    analysis: dict[str, Any] = {
        "gamma": settings.learner.gamma,
        "goals": sum(counts),  # each goal chooses one size
        "spaces": {"Omega0": {"sizes": sizes, "counts": counts}},
    }
    return RunOutput(
        complete=complete,
        iterations_done=done,
        seconds=time.perf_counter() - t0,
        curves={"iterations": points, "spaces": spaces, "global": glob},
        analysis=analysis,
        regions={
            "Omega0": [
                {
                    "lo": [-1, -1, -0.2],
                    "hi": [1, 1, 1],
                    "points": done,
                    "interest": {"policy": 0.0, "procedure": 0.0},
                }
            ]
        },
    )
