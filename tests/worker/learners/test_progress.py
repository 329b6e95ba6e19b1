"""The interest model is fed exactly the progress points of docs/model.md, "Interest model",
checked against brute force.

For each iteration: the goal, with ``p = D_before(goal) - D_after(goal)``, then each outcome of
the final record, in every space it reached, with ``p = D_before(outcome)``; ``D`` is the ``dn``
to the nearest outcome of that space in memory (1 where none). The spy records the calls and lets
the real interest model run. (Measured on IM-PB, seed 0: the goal's progress is above 0 in 2 % of
the first 1,000 iterations and 0.7 % of the next 5,000; docs/results.md says what follows.)
"""

from __future__ import annotations

import numpy as np
import pytest

from worker.learners.factory import make_learner
from worker.settings import RunSettings


def nearest_dn(space, point: np.ndarray, outcomes: np.ndarray) -> float:
    if len(outcomes) == 0:
        return 1.0
    diff = (outcomes - point) / (space.hi_array - space.lo_array)
    return min(1.0, float(np.sqrt((diff**2).sum(1)).min()) / np.sqrt(space.dim))


@pytest.mark.parametrize("algorithm", ["SAGG-RIAC", "IM-PB"])
def test_progress_points_follow_the_spec(algorithm: str):
    learner = make_learner(RunSettings(algorithm=algorithm, seed=5, iterations=1000))
    learner.run(20)  # a sparse memory: goals are still progressed on now and then
    spaces = learner.spaces_
    calls: list[tuple[int, np.ndarray, float, int]] = []
    real_add = learner.interest_.add

    def spy(space: int, point: np.ndarray, progress: float, strategy: int) -> None:
        calls.append((space, np.array(point), progress, strategy))
        real_add(space, point, progress, strategy)

    learner.interest_.add = spy
    seen_progress = 0
    for _ in range(150):
        before = [learner.memory_.space_outcomes(i).copy() for i in range(len(spaces))]
        calls.clear()
        rec = learner.step()
        after = [learner.memory_.space_outcomes(i) for i in range(len(spaces))]
        g, goal = rec.goal_space, np.array(rec.goal)
        final = rec.outcomes[-1]
        expected = [
            (
                g,
                spaces[g].normalize(goal),
                nearest_dn(spaces[g], goal, before[g]) - nearest_dn(spaces[g], goal, after[g]),
            )
        ]
        for s in spaces:
            value = final[s.slice]
            if not np.isnan(value).any():
                expected.append(
                    (s.index, s.normalize(value), nearest_dn(s, value, before[s.index]))
                )
        strategy = learner.strategies.index(rec.strategy)
        assert [c[0] for c in calls] == [e[0] for e in expected]
        for (space, point, p, st), (e_space, e_point, e_p) in zip(calls, expected, strict=True):
            assert st == strategy
            np.testing.assert_allclose(point, e_point, atol=1e-12)
            assert p == pytest.approx(e_p, abs=1e-12), (space, e_space)
        seen_progress += calls[0][2] > 0
    assert seen_progress > 0  # some goals were progressed on, so the difference was exercised
