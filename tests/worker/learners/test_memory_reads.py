"""The episodic memory's gathers (``policies``, ``policy``, ``chain``, ``outcomes_at``) against
their definitions on the stores' public views (``space_policies``, ``space_outcomes``), on
memories a real run filled (chained procedures included): the same bits, new arrays."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners import make_learner
from worker.settings import RunSettings


@pytest.fixture(scope="module")
def memory():
    learner = make_learner(RunSettings(algorithm="IM-PB", seed=4, iterations=400))
    learner.run(400)
    return learner.memory_


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 5), st.integers(0, 2**32 - 1), st.integers(1, 12))
def test_the_gathers_are_their_definitions(memory, space, seed, m) -> None:
    n = memory.space_count(space)
    if n == 0:
        return
    rng = np.random.default_rng(seed)
    positions = rng.integers(0, n, m)
    outcomes = memory.space_outcomes(space)
    views = memory.space_policies(space)
    got = memory.outcomes_at(space, positions)
    assert _same(got, outcomes[positions])
    j = int(positions[0])
    one = memory.outcomes_at(space, j)
    assert _same(one, outcomes[j])
    one[...] = 7.0  # a copy: the memory is unchanged
    assert not np.array_equal(outcomes[j], one)
    assert _same(memory.policy(space, j), views[j])
    size = int(memory.space_sizes(space)[j])
    same_size = np.flatnonzero(memory.space_sizes(space) == size)
    picked = same_size[rng.integers(0, same_size.size, m)]
    stacked = memory.policies(space, picked, size)
    assert _same(stacked, np.stack([views[int(p)] for p in picked]))
    others = [(s, int(rng.integers(0, memory.space_count(s)))) for s in memory.reached_spaces()]
    parts = [(space, j), *others[: rng.integers(1, 3)]]
    chained = memory.chain(parts)
    want = np.concatenate([memory.space_policies(s)[p] for s, p in parts])
    assert _same(chained, want)
    assert not chained.flags.writeable


def test_a_position_out_of_range_raises(memory) -> None:
    n = memory.space_count(0)
    with pytest.raises(IndexError):
        memory.outcomes_at(0, n)
    with pytest.raises(IndexError):
        memory.policy(0, n)
    with pytest.raises(IndexError):
        memory.chain([(0, 0), (0, n)])
    with pytest.raises(IndexError):
        memory.policies(0, np.array([0, n]), 1)
