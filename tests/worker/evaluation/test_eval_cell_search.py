"""The grouped search gives the former per-size scipy trees' histograms on a learner's memory."""

import numpy as np
import pytest

from tests.helpers import analysis_reference as reference
from worker.evaluation import cell_search
from worker.evaluation.analysis import analyse_readings, best_sizes_readings
from worker.learners import make_learner
from worker.settings import RunSettings
from worker.world.spaces import SPACES


@pytest.fixture(scope="module")
def impb_memory() -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """A real memory: IM-PB's after 3,000 iterations (repeated outcomes, sizes 1..10)."""
    learner = make_learner(RunSettings(algorithm="IM-PB", seed=3, iterations=3000))
    learner.run(3000)
    memory = learner.memory_
    return {i: (memory.space_outcomes(i), memory.space_sizes(i)) for i in (0, 1, 2)}


@pytest.mark.parametrize("workers", [1, 2])
def test_histograms_equal_the_reference_on_a_learners_memory(impb_memory, workers) -> None:
    """The analysis as a run makes it (both readings, the same goals) equals the oracle's
    histograms, and every goal's size too; threads split the cells without changing one."""
    gammas, goals = (1.2, 1.0), 30_000
    readings = analyse_readings(
        impb_memory, SPACES, gammas, goals, np.random.default_rng(5), max_size=10, workers=workers
    )
    rng = np.random.default_rng(5)  # the same goals, drawn as analyse_readings draws them
    for index in (0, 1, 2):
        space = SPACES[index]
        g = rng.uniform(space.lo_array, space.hi_array, size=(goals, space.dim))
        outcomes, sizes = impb_memory[index]
        chosen = best_sizes_readings(outcomes, sizes, space, gammas, g, workers=workers)
        for w, gamma in enumerate(gammas):
            expected = reference.best_sizes(outcomes, sizes, space, gamma, g, workers=1)
            np.testing.assert_array_equal(chosen[w], expected)
            counts = np.bincount(expected, minlength=11)[1:].tolist()
            assert readings[w]["spaces"][space.name]["counts"] == counts


@pytest.mark.parametrize("gamma", [0.8, 1.0, 1.2])
def test_goals_on_repeated_outcomes_and_below_one(impb_memory, gamma: float) -> None:
    """Goals exactly on the memory's outcomes (repeated ones at several sizes: ties) and a gamma
    below 1 (where repeated outcomes are all kept): still the oracle's answers."""
    space = SPACES[2]
    outcomes, sizes = impb_memory[2]
    rng = np.random.default_rng(11)
    goals = rng.uniform(space.lo_array, space.hi_array, size=(4000, space.dim))
    goals[:1000] = outcomes[rng.integers(0, len(outcomes), 1000)]
    chosen = best_sizes_readings(outcomes, sizes, space, (gamma,), goals, workers=1)[0]
    expected = reference.best_sizes(outcomes, sizes, space, gamma, goals, workers=1)
    np.testing.assert_array_equal(chosen, expected)


def test_cells_sort_every_goal_once_in_grid_order() -> None:
    rng = np.random.default_rng(2)
    goals = rng.random((500, 3))
    goals[:3] = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [-0.5, 2.0, 0.5]]  # borders and outside
    order, offsets = cell_search.sort_into_cells(goals, 4)
    assert sorted(order.tolist()) == list(range(500)) and offsets[-1] == 500
    assert len(offsets) == 4**3 + 1 and (np.diff(offsets) >= 0).all()
    cell = np.clip((goals * 4).astype(int), 0, 3) @ np.array([16, 4, 1])
    for c in range(4**3):
        members = order[offsets[c] : offsets[c + 1]]
        assert (cell[members] == c).all() and (np.diff(members) > 0).all()  # stable
    assert cell_search.cells_per_side(1_000_000, 3) > cell_search.cells_per_side(1000, 3) >= 1
