"""The memories' compact storage answers as the plain one did.

Three economies (issue 12, memory per iteration): a refined procedure's policy is stored as
references to the primitives of the entries it chains; an index stores its points raw and scales
them where a search or a build reads them; the procedural memory's two indexes of a space share
one buffer of points. Each must leave every answer as it was, bit for bit and tie for tie.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers.memories import add_entry, new_memory, policy_of
from worker.learners.nn.index import GroupedIndex


def test_a_chained_policy_is_stored_as_references_to_its_entries():
    memory = new_memory()
    add_entry(memory, policy_of(0.1, 3), 3, (0.2, -0.4, 0.1), row=1)  # Omega3: entry of size 2
    add_entry(memory, policy_of(0.5, 2), 3, (0.3, 0.0, 0.0))
    assert memory.distinct_primitives() == 5
    policy = memory.chain([(3, 0), (0, 4)])  # Omega3's size-2 entry, then Omega0's 5th: size 2
    want = np.concatenate((policy_of(0.1, 3)[:2], policy_of(0.5, 2)[:2]))
    np.testing.assert_array_equal(policy, want)
    assert not policy.flags.writeable  # it must stay what it refers to
    add_entry(memory, policy, 3, (0.0, 0.1, 0.2))
    assert memory.distinct_primitives() == 5  # no primitive copied
    policies = memory.space_policies(0)
    for k in range(4):
        np.testing.assert_array_equal(policies[len(policies) - 4 + k], want[: k + 1])
    np.testing.assert_array_equal(memory.policies(3, np.array([2]), 4)[0], want)
    # An equal array that is not the chained one is stored as new primitives.
    add_entry(memory, want.copy(), 3, (0.0, 0.1, 0.2))
    assert memory.distinct_primitives() == 9
    np.testing.assert_array_equal(memory.policy(3, 3), want)


def _points(rng: np.random.Generator, kind: int, n: int, dim: int) -> np.ndarray:
    if kind == 0:
        return rng.uniform(-3.0, 5.0, (n, dim))
    if kind == 1:  # a coarse lattice: equal distances everywhere
        return rng.integers(-2, 3, (n, dim)) / 2.0
    return np.repeat(rng.uniform(-3.0, 5.0, (n // 5 + 1, dim)), 5, axis=0)[:n]  # duplicates


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    kind=st.integers(0, 2),
    dim=st.integers(1, 5),
    batches=st.lists(st.integers(1, 40), min_size=1, max_size=25),
    min_tail=st.sampled_from([0, 5, 30]),
    brute_group=st.sampled_from([0, 8, 1000]),
)
def test_an_index_of_raw_points_answers_as_one_of_scaled_points(
    seed, kind, dim, batches, min_tail, brute_group
):
    """``scale=(lo, factor)``: the same trees, distances and ties as an index given the
    points scaled by numpy beforehand, and, sharing its points buffer, a second grouping
    answers as an index of its own."""
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-3.0, 0.0, dim)
    factor = 1.0 / (rng.uniform(0.5, 8.0, dim) * np.sqrt(dim))
    kw = {"big_fraction": 0.2, "min_tail": min_tail, "brute_group": brute_group}
    raw = GroupedIndex(dim, group_dtype=np.int16, scale=(lo, factor), **kw)
    shared = GroupedIndex(dim, group_dtype=np.int16, points=raw.points_buffer, scale=(lo, factor))
    plain, plain2 = GroupedIndex(dim, **kw), GroupedIndex(dim)
    stored = []
    weights = 1.7 ** np.arange(8)
    for m in batches:
        pts = _points(rng, kind, m, dim)
        grp, grp2 = rng.integers(1, 6, m), rng.integers(0, 4, m)
        raw.add(pts, grp)
        shared.add(pts, grp2)
        stored.append(pts)
        scaled = (pts - lo) * factor
        plain.add(scaled, grp)
        plain2.add(scaled, grp2)
        # the memories' queries are raw (scaled in the search), the others scaled
        q = _points(rng, kind, 1, dim)[0]
        x = (q - lo) * factor
        assert raw.nearest(x) == plain.nearest(x)
        half = len(raw) // 2
        assert raw.nearest_mixed_raw(q, half) == plain.nearest_mixed_raw(x, half)
        for cap in (None, int(rng.integers(1, 7))):
            assert raw.best_raw(q, weights, cap) == plain.best_raw(x, weights, cap)
            assert shared.best_raw(q, weights, cap) == plain2.best_raw(x, weights, cap)
        g, k = int(rng.integers(0, 7)), int(rng.integers(1, 12))
        for a, b in zip(raw.knn_raw(q, k, g), plain.knn_raw(x, k, g), strict=True):
            np.testing.assert_array_equal(a, b)
        for a, b in zip(shared.knn_raw(q, k, g), plain2.knn_raw(x, k, g), strict=True):
            np.testing.assert_array_equal(a, b)
        queries = rng.random((3, dim))
        for bound in (np.inf, 0.3):
            np.testing.assert_array_equal(
                raw.nearest_rows(queries, bound), plain.nearest_rows(queries, bound)
            )
    np.testing.assert_array_equal(raw.points, np.concatenate(stored))  # stored raw, once
    assert len(shared) == len(raw)
    queries = rng.random((10, dim))
    for a, b in zip(raw.nearest_many(queries), plain.nearest_many(queries), strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(
        raw.best_many(queries, weights), plain.best_many(queries, weights), strict=True
    ):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("dtype", [np.int16, np.int32])
def test_narrow_group_types_answer_as_int64(dtype):
    rng = np.random.default_rng(7)
    narrow, wide = GroupedIndex(3, min_tail=5, group_dtype=dtype), GroupedIndex(3, min_tail=5)
    weights = 1.2 ** np.arange(128)
    for _ in range(30):
        pts, grp = rng.integers(0, 4, (25, 3)) / 4.0, rng.integers(1, 100, 25)
        narrow.add(pts, grp)
        wide.add(pts, grp)
        x = rng.random(3)
        assert narrow.best_raw(x, weights, None) == wide.best_raw(x, weights, None)
        assert narrow.best_raw(x, weights, 50) == wide.best_raw(x, weights, 50)
        for a, b in zip(narrow.knn_raw(x, 5, 42), wide.knn_raw(x, 5, 42), strict=True):
            np.testing.assert_array_equal(a, b)
    assert narrow.groups.dtype == dtype
