"""The compiled ``d_att`` (``attained.attained_distance``) against its numpy definition
(``attained_reference``): on random episodes (any records reaching any spaces, goals in and out
of bounds), the same float, bit for bit (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.attained import attained_distance, attained_reference
from worker.learners.distance import Metric
from worker.world.spaces import SPACES, TOTAL_DIM


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 8), st.integers(0, len(SPACES) - 1), st.integers(0, 2**32 - 1))
def test_the_attained_distance_is_the_numpy_one(n, space, seed) -> None:
    rng = np.random.default_rng(seed)
    reached = rng.random((n, len(SPACES))) < rng.random()
    outcomes = np.where(
        np.repeat(reached, [s.dim for s in SPACES], axis=1),
        rng.uniform(-1.5, 1.5, (n, TOTAL_DIM)),
        np.nan,
    )
    s = SPACES[space]
    goal = rng.uniform(-1.2, 1.2, s.dim)
    metric = Metric(s)
    got = attained_distance(outcomes, reached, space, s.offset, goal, metric)
    want = attained_reference(outcomes, reached, space, s.offset, goal, metric)
    assert np.float64(got).tobytes() == np.float64(want).tobytes()


def test_no_record_reaching_the_space_attains_1() -> None:
    reached = np.zeros((3, len(SPACES)), dtype=bool)
    outcomes = np.full((3, TOTAL_DIM), np.nan)
    s = SPACES[2]
    assert attained_distance(outcomes, reached, 2, s.offset, np.zeros(s.dim), Metric(s)) == 1.0
