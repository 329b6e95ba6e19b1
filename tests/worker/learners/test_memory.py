"""The episodic memory: prefixes as entries, the read API, and the least-perf choice."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers.memories import add_entry, new_memory, policy_of
from worker.learners.distance import Metric
from worker.learners.memory import EpisodicMemory
from worker.world.spaces import SPACES, TOTAL_DIM

GOAL = np.array([0.2, -0.4, 0.1])


def point_at(dn: float) -> np.ndarray:
    """A point of Omega3 at normalized distance ``dn`` from GOAL (along x)."""
    # Omega3: width 2 per axis, d = 3: dn = |dx| / 2 / sqrt(3)
    return GOAL + np.array([dn * 2 * np.sqrt(3), 0.0, 0.0])


def test_every_prefix_is_an_entry_with_its_record():
    memory = new_memory()
    add_entry(memory, policy_of(0.1, 3), 3, point_at(0.2), row=1)
    assert len(memory) == 3
    np.testing.assert_array_equal(memory.space_sizes(0), [1, 2, 3])
    # Omega3 reached by record 1 only: the entry of size 2, whose policy is the first 2 primitives.
    np.testing.assert_array_equal(memory.space_sizes(3), [2])
    np.testing.assert_allclose(memory.space_outcomes(3), [point_at(0.2)])
    np.testing.assert_array_equal(memory.space_policies(3)[0], policy_of(0.1, 3)[:2])
    assert memory.space_outcomes(1).shape == (0, 3)
    assert memory.reached_spaces() == [0, 3]


@pytest.mark.parametrize(("gamma", "chosen_size"), [(1.2, 1), (1.0, 3)])
def test_shorter_policy_beats_slightly_nearer_long_one_when_gamma_says_so(gamma, chosen_size):
    # Worked by hand: size 1 at dn 0.11 -> perf 0.11 * 1.2 = 0.132;
    #                 size 3 at dn 0.10 -> perf 0.10 * 1.728 = 0.1728. gamma = 1: 0.11 vs 0.10.
    memory = new_memory(gamma)
    add_entry(memory, policy_of(0.3, 3), 3, point_at(0.10))
    add_entry(memory, policy_of(0.5, 1), 3, point_at(0.11))
    best = memory.best(3, GOAL)
    assert best is not None
    assert best.size == chosen_size
    assert best.dn == pytest.approx(0.10 if chosen_size == 3 else 0.11)
    assert best.perf == pytest.approx(best.dn * gamma**chosen_size)
    # The nearest outcome is the long policy's, whatever gamma.
    assert memory.nearest_distance(3, GOAL) == pytest.approx(0.10)


def test_best_respects_a_size_cap_and_batched_best_agrees():
    memory = new_memory()
    add_entry(memory, policy_of(0.3, 1), 3, point_at(0.30))
    add_entry(memory, policy_of(0.5, 4), 3, point_at(0.01))
    assert memory.best(3, GOAL).size == 4
    assert memory.best(3, GOAL, max_size=3).size == 1
    assert memory.best(3, GOAL, max_size=0) is None
    perf, pos = memory.best_many(3, GOAL[None])
    assert memory.space_sizes(3)[pos[0]] == 4
    assert perf[0] == pytest.approx(0.01 * 1.2**4)


def test_dn_is_normalized_by_bounds_and_dimension():
    metric = Metric(SPACES[0])  # Omega0: x, y in [-1, 1], z in [-0.2, 1]
    a = np.array([-1.0, -1.0, -0.2])
    b = np.array([1.0, 1.0, 1.0])
    assert metric.dn(a, b) == pytest.approx(1.0)
    assert np.linalg.norm(metric.scale(a) - metric.scale(b)) == pytest.approx(1.0)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.sets(st.integers(0, 5), max_size=6), max_size=8), st.integers(0, 2**32 - 1))
def test_reached_spaces_and_distances_follow_the_stores(adds, seed):
    """``reached_spaces`` and ``reaches_any`` are the stores' emptiness; ``distance_list`` is
    ``distances`` as floats."""
    rng = np.random.default_rng(seed)
    memory = EpisodicMemory(SPACES, 1.2, 13)
    for spaces in adds:
        n = int(rng.integers(1, 4))
        reached = np.zeros((n, len(SPACES)), dtype=bool)
        outcomes = np.full((n, TOTAL_DIM), np.nan)
        for space in spaces:
            k = int(rng.integers(n))
            reached[k, space] = True
            outcomes[k, SPACES[space].slice] = rng.uniform(-1, 1, SPACES[space].dim)
        memory.add(rng.uniform(-1, 1, (n, 13)), outcomes, reached)
        want = [i for i in range(len(SPACES)) if memory.space_count(i)]
        assert memory.reached_spaces() == want
        assert memory.reaches_any() == bool(want)
        asked = [int(i) for i in rng.integers(len(SPACES), size=3)]
        points = [rng.uniform(-1, 1, SPACES[i].dim) for i in asked]
        got = memory.distance_list(asked, points)
        assert all(type(d) is float for d in got)
        assert np.array(got).tobytes() == memory.distances(asked, points).tobytes()
