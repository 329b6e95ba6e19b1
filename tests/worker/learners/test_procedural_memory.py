"""The procedural memory's gathers against their numpy definitions: a tuple's subtasks side by
side (one gather through the tuple's layout) are the per-subtask slices concatenated, and the
k-nearest procedures' raw outcomes are the stored ones (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.distance import Metric
from worker.learners.procedural_memory import ProceduralMemory
from worker.world.spaces import SPACES


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 4), st.integers(1, 40), st.integers(0, 2**32 - 1))
def test_subtasks_are_the_slices_concatenated(arity, n, seed) -> None:
    rng = np.random.default_rng(seed)
    memory = ProceduralMemory(SPACES, 1.2, arity=arity)
    kept = []
    for _ in range(n):
        spaces = tuple(int(s) for s in rng.integers(len(SPACES), size=arity))
        refined = [rng.uniform(-1, 1, SPACES[s].dim) for s in spaces]
        credited = [(int(i), rng.uniform(-1, 1, SPACES[i].dim)) for i in set(spaces)]
        memory.add(spaces, refined, credited, int(rng.integers(1, 6)))
        kept.append((spaces, refined))
    spaces = kept[int(rng.integers(n))][0]
    ids = np.array([j for j, (s, _) in enumerate(kept) if s == spaces])
    want = np.array(
        [
            np.concatenate(
                [Metric(SPACES[s]).normalize(t) for s, t in zip(spaces, kept[j][1], strict=True)]
            )
            for j in ids
        ]
    )
    assert memory.subtasks(ids, spaces).tobytes() == want.tobytes()
    i = spaces[0]
    _, raw, got_ids = memory.knn(i, np.zeros(SPACES[i].dim), 5, spaces)
    stored = memory._stores[i]
    positions = [int(np.flatnonzero(stored.ids.view == p)[0]) for p in got_ids]
    assert raw.tobytes() == stored.raw.view[positions].tobytes()
