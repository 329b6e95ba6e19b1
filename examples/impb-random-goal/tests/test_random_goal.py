"""The example plugin's own tests, as a plugin's author writes them: the lab's conformance check,
then what makes this learner random goal exploration."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
from impb_random_goal import RANDOM_GOAL, RandomGoalSettings

from worker.plugins import registry
from worker.settings import RunSettings
from worker.testing import check_learner

ITERATIONS = 600


def test_the_installed_learner_is_this_declaration() -> None:
    assert registry.learner("Random-Goal") is RANDOM_GOAL


def test_the_declaration_loads_no_algorithm_code() -> None:
    """The server imports the declaration (settings, names); only workers import the learner."""
    code = (
        "import sys, impb_random_goal; "
        "print(sorted(m for m in sys.modules if m == 'impb_random_goal.learner' "
        "or m.startswith(('worker.learners.algorithms', 'worker.learners.memory', 'numba'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert out == "[]"


def test_it_conforms() -> None:
    check_learner(RANDOM_GOAL)


def test_it_conforms_exploring_locally() -> None:
    """Mostly local exploration (the regression on the memory's neighbours) from the start, so
    that determinism and replay are checked on that path too."""
    settings = RandomGoalSettings(max_random_size=2, explore_base=0.2, explore_slope=0.0)
    check_learner(RANDOM_GOAL, settings=settings)


def _records(seed: int = 0) -> list:
    from worker.learners.factory import make_learner, make_world

    settings = RunSettings(algorithm="Random-Goal", seed=seed, iterations=ITERATIONS)
    world = make_world(settings)
    learner = make_learner(settings, world)
    out = []
    for _ in range(ITERATIONS):
        plan = learner.produce()
        out.append(learner.perceive(plan, world.execute(plan.policy)))
    return out


def test_goals_are_uniform_over_the_spaces_and_inside_their_bounds() -> None:
    records = _records()
    shape = registry.world("arm").shape(registry.world("arm").settings())
    counts = np.bincount([r.goal_space for r in records], minlength=shape.n_spaces)
    # Uniform: each of the 6 spaces gets 100 of 600 goals; 4 standard deviations either side.
    sd = np.sqrt(ITERATIONS * (1 / 6) * (5 / 6))
    assert (np.abs(counts - ITERATIONS / 6) < 4 * sd).all(), counts
    for r in records:
        space = shape.spaces[r.goal_space]
        goal = np.asarray(r.goal)
        assert goal.shape == (space.dim,)
        assert ((goal >= space.lo_array) & (goal <= space.hi_array)).all()


def test_it_explores_locally_once_its_memory_reaches_the_goals() -> None:
    """The policy strategy's random-or-local rule: random at first (nothing in memory, d* = 1),
    then local more and more often as the memory covers the spaces."""
    records = _records()
    assert {r.strategy for r in records} == {"policy"}
    local = [r.exploration == "local" for r in records]
    assert records[0].exploration == "random"
    assert sum(local[-200:]) > sum(local[:200]) > 0
    assert all(r.mode is None and r.procedure is None for r in records)
