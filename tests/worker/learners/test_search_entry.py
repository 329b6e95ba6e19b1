"""The searches through a forest table answer exactly what the searches called directly do."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.nn import search, search_entry
from worker.learners.nn.index import NO_CAP, PROBE, GroupedIndex


def _direct(index: GroupedIndex) -> tuple:
    """The searches' leading arguments, one by one (``search.forest_best_raw``'s order)."""
    f = index._forest
    return (
        index.points_buffer.data,
        *index.scale,
        index.group_buffer.data,
        index._n_indexed,
        *f.trees_args,
        f.level_groups,
        PROBE,
        f.fscr,
        f.iscr,
    )


def _same(a: object, b: object) -> bool:
    """Equal to the bit (NaN and the sign of zero included), element for element."""
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    x, y = np.asarray(a), np.asarray(b)
    return x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()


@settings(max_examples=60, deadline=None)
@given(
    dim=st.integers(1, 5),
    seed=st.integers(0, 2**32 - 1),
    batches=st.lists(st.integers(1, 40), min_size=1, max_size=12),
    min_tail=st.integers(0, 20),
    brute_group=st.sampled_from([0, 3, 1000]),
    group_dtype=st.sampled_from([np.int16, np.int32, np.int64]),
)
def test_the_table_path_answers_what_the_direct_call_does(
    dim, seed, batches, min_tail, brute_group, group_dtype
):
    rng = np.random.default_rng(seed)
    lo, factor = rng.normal(size=dim), rng.random(dim) + 0.5
    index = GroupedIndex(
        dim,
        min_tail=min_tail,
        brute_group=brute_group,
        group_dtype=group_dtype,
        scale=(lo, factor),
    )
    weights = 1.1 ** np.arange(8)
    for m in batches:
        index.add(rng.random((m, dim)) * 3 - 1, rng.integers(0, 7, m))
        index.sync()
        n = len(index)
        table = index._searched()
        direct = _direct(index)
        for _ in range(3):
            raw = rng.random(dim) * 3 - 1
            cap = int(rng.choice([NO_CAP, int(rng.integers(0, 7))]))
            assert _same(
                search_entry.best_raw(table, n, weights, raw, cap),
                search.forest_best_raw(*direct, n, weights, raw, cap),
            )
            boundary = int(rng.integers(0, n + 1))
            assert _same(
                search_entry.nearest_mixed_raw(table, n, raw, boundary),
                search.forest_nearest_mixed_raw(
                    *direct[:3], *direct[4:11], *direct[13:], n, raw, boundary
                ),
            )
            k, group = int(rng.integers(1, 20)), int(rng.integers(0, 7))
            assert _same(
                search_entry.knn_raw(table, n, raw, k, group),
                search.forest_knn_raw(*direct[:12], *direct[13:], n, raw, k, group),
            )
        # and the index's own queries are the table path's
        raw = rng.random(dim)
        assert _same(
            index.best_raw(raw, weights), search_entry.best_raw(table, n, weights, raw, NO_CAP)
        )


def test_the_index_binds_a_table_again_only_when_an_array_is_replaced():
    index = GroupedIndex(2, min_tail=1000, group_dtype=np.int16, scale=(np.zeros(2), np.ones(2)))
    index.add(np.ones((3, 2)), np.ones(3, dtype=np.int16))
    first = index._searched()
    index.add_one(np.zeros(2), 2)
    assert index._searched() is first  # the same buffers: the table sees the new row
    index.add(np.ones((200, 2)), np.ones(200, dtype=np.int16))  # the buffers grow
    assert index._searched() is not first
    index.sync(force=True)  # a rebuild
    assert index._searched() is not first


def test_groups_of_another_dtype_are_refused():
    with pytest.raises(ValueError):
        GroupedIndex(2, group_dtype=np.uint8, scale=(np.zeros(2), np.ones(2)))
