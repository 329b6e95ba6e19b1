"""The procedural memory's gathers against their numpy definitions: a tuple's subtasks side by
side (rows of the tuple's own buffer) are the per-subtask slices concatenated, and the
k-nearest procedures' raw outcomes are the stored ones (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.distance import Metric
from worker.learners.procedural_memory import ProceduralMemory
from worker.world.spaces import SPACES


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 4), st.integers(1, 100), st.integers(0, 2**32 - 1))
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
    # One buffer per tuple, in the order the tuples came, a row per procedure of it, in order,
    # holding only its subtasks' components (no padding).
    tuples = list(dict.fromkeys(s for s, _ in kept))
    assert list(memory._subtasks) == tuples
    for key in tuples:
        mine = [j for j, (s, _) in enumerate(kept) if s == key]
        rows = memory._subtasks[key].view
        assert rows.shape == (len(mine), sum(SPACES[s].dim for s in key))
        assert not np.isnan(rows).any()
        assert memory._subtask_rows.view[mine].tolist() == list(range(len(mine)))
    i = spaces[0]
    _, raw, got_ids = memory.knn(i, np.zeros(SPACES[i].dim), 5, spaces)
    stored = memory._stores[i]
    positions = [int(np.flatnonzero(stored.ids.view == p)[0]) for p in got_ids]
    assert raw.tobytes() == stored.raw.view[positions].tobytes()
    assert got_ids.dtype == stored.ids.view.dtype


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 300), st.integers(0, 2**32 - 1))
def test_best_and_knn_are_the_queries_of_numpy_scaled_outcomes(n, seed) -> None:
    """The least-perf procedure and the k nearest of a tuple, asked with the raw goal (scaled in
    the compiled search), are those an index of the numpy-scaled credited outcomes gives for the
    numpy-scaled goal: the same distances to the last bit and the same procedures, ties
    (repeated outcomes) included."""
    from worker.learners.nn.index import GroupedIndex

    rng = np.random.default_rng(seed)
    memory = ProceduralMemory(SPACES, 1.2)
    i = int(rng.integers(len(SPACES)))
    metric = Metric(SPACES[i])
    by_size, by_tuple = GroupedIndex(metric.dim), GroupedIndex(metric.dim)
    pids = []
    for _ in range(n):
        spaces = (i, int(rng.integers(len(SPACES))))
        refined = [rng.uniform(-1, 1, SPACES[s].dim) for s in spaces]
        raw = rng.uniform(-1, 1, metric.dim) if rng.random() < 0.7 else np.full(metric.dim, 0.5)
        size = int(rng.integers(1, 6))
        pids.append(memory.add(spaces, refined, [(i, raw)], size))
        scaled = metric.scale(raw)[None]
        by_size.add(scaled, np.array([size]))
        by_tuple.add(scaled, np.array([spaces[0] * len(SPACES) + spaces[1]]))
    for _ in range(5):
        goal = rng.uniform(-1, 1, metric.dim) if rng.random() < 0.7 else np.full(metric.dim, 0.5)
        q = metric.scale(goal)
        got = memory.best(i, goal)
        perf, d, j, _, _ = by_size.best_raw(q, memory._weights)
        assert got is not None
        assert (got.procedure, got.perf, got.dn) == (pids[j], perf, d)
        spaces = memory.spaces_of(got.procedure)
        dists, _, ids = memory.knn(i, goal, 6, spaces)
        d_ref, j_ref = by_tuple.knn_raw(q, 6, spaces[0] * len(SPACES) + spaces[1])
        assert dists.tobytes() == d_ref.tobytes()
        assert ids.tolist() == [pids[k] for k in j_ref.tolist()]
