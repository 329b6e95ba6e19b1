"""Episode logs made up for the dashboard's tests: real world executions of random policies, with
made-up learner choices (strategy, goal space, goal)."""

from __future__ import annotations

import numpy as np

from worker.protocol import STRATEGIES, EpisodeBatch, EpisodeRecord
from worker.world import World
from worker.world.spaces import SPACES


def random_log(n: int = 300, seed: int = 0) -> EpisodeBatch:
    """Random policies of 1..4 primitives executed in the world; made-up choices."""
    rng = np.random.default_rng(seed)
    world = World()
    records = []
    for it in range(n):
        size = int(rng.integers(1, 5))
        policy = rng.uniform(-1, 1, (size, 13))
        strategy = STRATEGIES[int(rng.integers(0, 3))]
        g = int(rng.integers(-1, 6))
        goal = None if g < 0 else tuple(rng.uniform(-1, 1, SPACES[g].dim))
        records.append(
            EpisodeRecord(
                iteration=it,
                strategy=strategy,  # type: ignore[arg-type]
                mode=None,
                goal_space=None if g < 0 else g,
                goal=goal,
                exploration=None,
                procedure=None,
                policy=policy,
                outcomes=world.execute(policy).outcomes,
            )
        )
    return EpisodeBatch.from_records(records)
