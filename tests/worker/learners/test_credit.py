"""The credited points of an episode (``credit.credited``) against their definition: with
``"final"``, the last record's outcome in each space it reached, ``outcomes[-1][space.slice]``,
in the spaces' order (hypothesis, on random episodes); and their rows in an episodic memory
(``credited_rows``), which hold those outcomes."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.credit import credited, credited_rows
from worker.learners.memory import EpisodicMemory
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


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.integers(1, 6), min_size=1, max_size=6),
    st.sampled_from(["final", "every"]),
    st.integers(0, 2**32 - 1),
)
def test_a_credited_points_row_in_the_memory_holds_it(sizes, credit, seed) -> None:
    """Episodes stored one after another: each credited point's row (from ``credited``'s
    positions and the counts around the store) is that point in the memory, bit for bit;
    resting outcomes repeat, so ``"every"`` drops some records (the others' outcomes are
    distinct: a wrong row cannot hold the same value)."""
    rng = np.random.default_rng(seed)
    memory = EpisodicMemory(SPACES, 1.2, 3)
    for n in sizes:
        reached = rng.random((n, len(SPACES))) < 0.6
        outcomes = rng.random((n, TOTAL_DIM))
        for k in range(1, n):
            if rng.random() < 0.4:  # a record repeating its predecessor's outcomes
                outcomes[k] = outcomes[k - 1]
        positions: list[int] = []
        points = credited(outcomes, reached, SPACES, credit, positions)
        before = memory.space_counts()
        memory.add(rng.random((n, 3)), outcomes, reached)
        rows = credited_rows(points, positions, before, memory.space_counts())
        assert len(rows) == len(points)
        for (i, value), row in zip(points, rows, strict=True):
            assert before[i] <= row < memory.space_count(i)
            assert memory.space_outcomes(i)[row].tobytes() == value.tobytes()
