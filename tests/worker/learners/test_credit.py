"""The credited points of an episode (``credit.credited``) against their definition: with
``"final"``, the last record's outcome in each space it reached, ``outcomes[-1][space.slice]``,
in the spaces' order (hypothesis, on random episodes)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.credit import credited
from worker.world.spaces import SPACES, TOTAL_DIM


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 8), st.integers(0, 2**32 - 1))
def test_the_final_credit_is_the_last_records_outcomes(n, seed) -> None:
    rng = np.random.default_rng(seed)
    reached = rng.random((n, len(SPACES))) < rng.random()
    outcomes = np.where(
        np.repeat(reached, [s.dim for s in SPACES], axis=1),
        rng.uniform(-1.5, 1.5, (n, TOTAL_DIM)),
        np.nan,
    )
    got = credited(outcomes, reached, SPACES, "final")
    want = [(i, outcomes[-1][s.slice]) for i, s in enumerate(SPACES) if reached[-1, i]]
    assert [i for i, _ in got] == [i for i, _ in want]
    assert all(a.tobytes() == b.tobytes() for (_, a), (_, b) in zip(got, want, strict=True))
