"""The interest model is fed exactly the points docs/progress.md names, checked by brute force.

For each iteration: the goal, then each outcome of the final record, in every space it reached,
with its novelty ``D_before(outcome)``; ``D`` is the ``dn`` to the nearest outcome of that space
in memory (1 where none). The goal's value is ``D_before(goal) - D_after(goal)`` under
``memory`` and the competence ``-d_att`` under ``sgim-acts``, ``d_att`` being the least ``dn``
to the goal over every record of the episode reaching the goal's space (1 where none does).
The spy records the calls and lets the real interest model run. (Measured under ``memory`` on
IM-PB, seed 0: the goal's value is above 0 in 2 % of the first 1,000 iterations and 0.7 % of
the next 5,000, which is why ``sgim-acts`` is the default.)
"""

from __future__ import annotations

import numpy as np
import pytest

from worker.learners.config import LearnerConfig
from worker.learners.factory import make_learner
from worker.learners.interest_tree import GOAL, OUTCOME
from worker.settings import RunSettings


def nearest_dn(space, point: np.ndarray, outcomes: np.ndarray) -> float:
    if len(outcomes) == 0:
        return 1.0
    diff = (outcomes - point) / (space.hi_array - space.lo_array)
    return min(1.0, float(np.sqrt((diff**2).sum(1)).min()) / np.sqrt(space.dim))


def attempt_dn(space, goal: np.ndarray, outcomes: np.ndarray) -> float:
    """The least dn from the goal to the episode's records reaching the space (1 if none)."""
    rows = outcomes[:, space.slice]
    rows = rows[~np.isnan(rows).any(axis=1)]
    if len(rows) == 0:
        return 1.0
    diff = (rows - goal) / (space.hi_array - space.lo_array)
    return float(np.sqrt((diff**2).sum(1)).min()) / np.sqrt(space.dim)


@pytest.mark.parametrize("progress", ["memory", "sgim-acts"])
@pytest.mark.parametrize("algorithm", ["SAGG-RIAC", "IM-PB"])
def test_points_follow_the_measure(algorithm: str, progress: str):
    settings = RunSettings(
        algorithm=algorithm, seed=5, iterations=1000, learner=LearnerConfig(progress=progress)
    )
    learner = make_learner(settings)
    learner.run(20)  # a sparse memory: goals are still progressed on now and then
    spaces = learner.spaces_
    calls: list[tuple[int, np.ndarray, float, int, int]] = []
    real_add = learner.interest_.add_episode

    def spy(g: int, goal: np.ndarray, value: float, strategy: int, points, novelties, rows):
        """Each point of the iteration as (space, normalized point, value, strategy, kind);
        each outcome's row in the memory is that outcome."""
        calls.append((g, np.array(goal), value, strategy, GOAL))
        for (i, raw), d, row in zip(points, novelties, rows, strict=True):
            calls.append((i, spaces[i].normalize(raw), d, strategy, OUTCOME))
            assert learner.memory_.space_outcomes(i)[row].tobytes() == raw.tobytes()
        real_add(g, goal, value, strategy, points, novelties, rows)

    learner.interest_.add_episode = spy
    seen_positive, seen_earlier = 0, 0
    for _ in range(150):
        before = [learner.memory_.space_outcomes(i).copy() for i in range(len(spaces))]
        calls.clear()
        rec = learner.step()
        after = [learner.memory_.space_outcomes(i) for i in range(len(spaces))]
        g, goal = rec.goal_space, np.array(rec.goal)
        final = rec.outcomes[-1]
        if progress == "memory":
            d_before = nearest_dn(spaces[g], goal, before[g])
            goal_value = d_before - nearest_dn(spaces[g], goal, after[g])
        else:
            goal_value = -attempt_dn(spaces[g], goal, rec.outcomes)
            # an earlier record nearer to the goal than the final one (or the only one there)
            seen_earlier += goal_value > -attempt_dn(spaces[g], goal, rec.outcomes[-1:])
        expected = [(g, spaces[g].normalize(goal), goal_value, GOAL)]
        for s in spaces:
            value = final[s.slice]
            if not np.isnan(value).any():
                expected.append(
                    (s.index, s.normalize(value), nearest_dn(s, value, before[s.index]), OUTCOME)
                )
        strategy = learner.strategies.index(rec.strategy)
        assert [(c[0], c[4]) for c in calls] == [(e[0], e[3]) for e in expected]
        for (space, point, p, st, _), (e_space, e_point, e_p, _) in zip(
            calls, expected, strict=True
        ):
            assert st == strategy
            np.testing.assert_allclose(point, e_point, atol=1e-12)
            assert p == pytest.approx(e_p, abs=1e-12), (space, e_space)
        seen_positive += calls[0][2] > 0
    if progress == "memory":
        assert seen_positive > 0  # some goals were progressed on: the difference was exercised
    else:
        assert seen_positive == 0  # a competence is never above 0
        assert seen_earlier > 0  # d_att over every record, not the final one, was exercised
