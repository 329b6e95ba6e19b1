"""The runner executes, the learner produces and perceives (docs/architecture.md, "worker/").

A learner built with a world that refuses to execute, driven by the runner's ``step`` with a
real world, gives the records ``Learner.step`` gives with the learner's own world: so neither
``produce`` nor ``perceive`` executes the world, and the split changes nothing in the run.
"""

from __future__ import annotations

import numpy as np
import pytest

from worker.learners import make_learner
from worker.learners.declarations import ALGORITHMS
from worker.protocol import EpisodeRecord
from worker.runner import step
from worker.settings import RunSettings
from worker.world import Execution, World

ITERATIONS = 150


class RefusingWorld(World):
    """The world's spaces and settings, but no execution."""

    def execute(self, policy: object, trajectory: bool = False) -> Execution:
        raise AssertionError("the learner executed the world itself")


def same(a: EpisodeRecord, b: EpisodeRecord) -> bool:
    return (
        (a.iteration, a.strategy, a.mode, a.goal_space, a.goal, a.exploration, a.procedure)
        == (b.iteration, b.strategy, b.mode, b.goal_space, b.goal, b.exploration, b.procedure)
        and a.policy.tobytes() == b.policy.tobytes()
        and np.array_equal(a.outcomes, b.outcomes, equal_nan=True)
    )


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_runner_executes_and_the_learner_never_does(algorithm: str) -> None:
    settings = RunSettings(algorithm=algorithm, seed=5, iterations=ITERATIONS)
    world = World(settings.world)
    learner = make_learner(settings, RefusingWorld(settings.world))
    driven = [step(learner, world) for _ in range(ITERATIONS)]

    alone = make_learner(settings).run(ITERATIONS)
    assert len(driven) == len(alone) == ITERATIONS
    assert all(same(a, b) for a, b in zip(driven, alone, strict=True))
    if algorithm in ("Random-PB", "IM-PB"):  # the procedures' path was taken, not only policies
        assert any(r.procedure is not None for r in driven)
    with pytest.raises(AssertionError, match="executed the world"):
        learner.step()  # the refusing world does refuse: the comparison above means something


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_produce_learns_nothing_perceive_learns_the_execution(algorithm: str) -> None:
    settings = RunSettings(algorithm=algorithm, seed=2, iterations=40)
    world = World(settings.world)
    learner = make_learner(settings, world)
    learner.run(30)
    entries = len(learner.memory_.space_outcomes(0))
    plan = learner.produce()
    assert (learner.iteration_, len(learner.memory_.space_outcomes(0))) == (30, entries)
    execution = world.execute(plan.policy)
    record = learner.perceive(plan, execution)
    assert learner.iteration_ == record.iteration == 31
    assert len(learner.memory_.space_outcomes(0)) == entries + int(execution.reached[:, 0].sum())
    assert record.policy is plan.policy and record.outcomes is execution.outcomes
