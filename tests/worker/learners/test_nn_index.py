"""The incremental index answers exactly what brute force answers, whatever the rebuild state."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.nn.index import GroupedIndex

WEIGHTS = 1.2 ** np.arange(8)


def brute_best(points, groups, q, max_group=None):
    d = np.linalg.norm(points - q, axis=1)
    perf = d * WEIGHTS[groups]
    if max_group is not None:
        perf = np.where(groups <= max_group, perf, np.inf)
    return perf.min()


@st.composite
def scenarios(draw):
    dim = draw(st.integers(1, 4))
    seed = draw(st.integers(0, 2**32 - 1))
    batches = draw(st.lists(st.integers(1, 12), min_size=1, max_size=25))
    min_tail = draw(st.integers(0, 10))
    fraction = draw(st.sampled_from([0.0, 0.1, 0.5, 2.0]))  # 0: always rebuild the big level
    brute_group = draw(st.sampled_from([0, 3, 1000]))  # groups by tree, mixed, by brute force
    return dim, seed, batches, min_tail, fraction, brute_group


@settings(max_examples=80, deadline=None)
@given(scenarios())
def test_index_equals_brute_force(scenario):
    dim, seed, batches, min_tail, fraction, brute_group = scenario
    rng = np.random.default_rng(seed)
    index = GroupedIndex(dim, big_fraction=fraction, min_tail=min_tail, brute_group=brute_group)
    all_points = np.empty((0, dim))
    all_groups = np.empty(0, dtype=np.int64)
    for m in batches:
        pts = rng.random((m, dim))
        grp = rng.integers(1, 6, m)
        index.add(pts, grp)
        all_points = np.vstack((all_points, pts))
        all_groups = np.concatenate((all_groups, grp))
        q = rng.random(dim)
        dists = np.linalg.norm(all_points - q, axis=1)

        d, j = index.nearest(q)
        assert np.isclose(d, dists.min(), rtol=0, atol=1e-12)
        assert np.isclose(dists[j], d, rtol=0, atol=1e-12)

        max_group = int(rng.integers(1, 7))
        for cap in (None, max_group):
            perf, dist, j, near, group = index.best_raw(q, WEIGHTS, cap)
            assert np.isclose(near, dists.min(), rtol=0, atol=1e-12)
            expected = brute_best(all_points, all_groups, q, cap)
            if np.isinf(expected):
                assert j == -1
                continue
            assert np.isclose(perf, expected, rtol=1e-12, atol=1e-15)
            assert np.isclose(dists[j] * WEIGHTS[all_groups[j]], perf, rtol=1e-12, atol=1e-15)
            assert np.isclose(dist, dists[j], rtol=0, atol=1e-12)
            assert cap is None or all_groups[j] <= cap
            assert group == all_groups[j]

        g = int(rng.integers(1, 6))
        k = int(rng.integers(1, 12))
        kd, kj = index.knn_raw(q, k, g)
        members = np.flatnonzero(all_groups == g)
        expected_d = np.sort(dists[members])[:k]
        np.testing.assert_allclose(kd, expected_d, rtol=0, atol=1e-12)
        assert set(all_groups[kj].tolist()) <= {g}
        np.testing.assert_allclose(dists[kj], kd, rtol=0, atol=1e-12)
        assert len(set(kj.tolist())) == kj.size

    queries = rng.random((20, dim))
    dm = np.linalg.norm(all_points[None] - queries[:, None], axis=2)
    nd, _ = index.nearest_many(queries)
    np.testing.assert_allclose(nd, dm.min(axis=1), rtol=0, atol=1e-12)
    bp, bj = index.best_many(queries, WEIGHTS)
    expected = (dm * WEIGHTS[all_groups][None]).min(axis=1)
    np.testing.assert_allclose(bp, expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dm[np.arange(20), bj] * WEIGHTS[all_groups[bj]], bp, rtol=1e-12)


def test_rebuilds_are_geometric_not_per_query():
    """A memory growing by a few points per query is rebuilt O(log n) times, not n times."""
    rng = np.random.default_rng(0)
    index = GroupedIndex(3)
    for _ in range(5_000):
        index.add(rng.random((3, 3)), rng.integers(1, 4, 3))
        index.nearest(rng.random(3))
    assert 5 <= index.rebuilds <= 300


def test_empty_index_answers_nothing():
    index = GroupedIndex(2)
    assert index.nearest(np.zeros(2)) == (np.inf, -1)
    assert index.best_raw(np.zeros(2), WEIGHTS) == (np.inf, np.inf, -1, np.inf, -1)
    assert index.nearest_mixed_raw(np.zeros(2), 0) == np.inf
    d, j = index.knn_raw(np.zeros(2), 3, 1)
    assert d.size == 0 and j.size == 0


@settings(max_examples=60, deadline=None)
@given(scenarios())
def test_raw_queries_equal_the_queries_of_numpy_scaled_points(scenario):
    """``best_raw``, ``nearest_mixed_raw`` and ``knn_raw`` scale the query in the compiled call:
    the same bits and the same entries as an index of the points scaled by numpy
    (``(raw - lo) * factor``), asked the query scaled by numpy."""
    dim, seed, batches, min_tail, fraction, brute_group = scenario
    rng = np.random.default_rng(seed)
    lo = rng.normal(0.0, 3.0, dim)
    factor = 1.0 / (rng.random(dim) * 5.0 + 0.1) / np.sqrt(dim)
    kw = {"big_fraction": fraction, "min_tail": min_tail, "brute_group": brute_group}
    index = GroupedIndex(dim, group_dtype=np.int16, scale=(lo, factor), **kw)
    plain = GroupedIndex(dim, **kw)
    for m in batches:
        # duplicates included: ties decide which entry is returned
        pts = lo + rng.random((m, dim)) * 4.0
        pts[rng.random(m) < 0.3] = pts[0]
        grp = rng.integers(1, 6, m)
        index.add(pts, grp)
        plain.add((pts - lo) * factor, grp)
        raw = lo + rng.random(dim) * 4.0
        q = (raw - lo) * factor
        cap = None if rng.random() < 0.5 else int(rng.integers(1, 7))
        expected = plain.best_raw(q, WEIGHTS, cap)
        got = index.best_raw(raw, WEIGHTS, cap)
        assert got == expected
        assert got[4] == (-1 if got[2] < 0 else int(index.groups[got[2]]))
        boundary = int(rng.integers(0, len(index) + 1))
        assert index.nearest_mixed_raw(raw, boundary) == plain.nearest_mixed_raw(q, boundary)
        group = int(rng.integers(1, 6))
        d, j = index.knn_raw(raw, 4, group)
        d_ref, j_ref = plain.knn_raw(q, 4, group)
        assert d.tolist() == d_ref.tolist()
        assert j.tolist() == j_ref.tolist()


@settings(max_examples=80, deadline=None)
@given(
    st.integers(1, 4),
    st.integers(0, 2**32 - 1),
    st.integers(1, 120),
    st.one_of(st.none(), st.integers(0, 6)),
)
def test_the_tail_scan_is_the_first_least_perf_of_numpy(dim, seed, n, cap):
    """An unindexed tail is scanned for the first least ``sqrt(einsum) * w[group]``, ties
    (duplicates, equal products) included, whichever square roots it skips."""
    rng = np.random.default_rng(seed)
    points = rng.integers(0, 3, (n, dim)) / 2.0  # coarse: many equal distances
    groups = rng.integers(1, 6, n)
    index = GroupedIndex(dim, min_tail=10**6)
    index.add(points, groups)
    q = rng.integers(0, 3, dim) / 2.0
    diff = points - q
    d = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    perf = np.where(groups <= (cap if cap is not None else 99), d * WEIGHTS[groups], np.inf)
    j = int(np.argmin(perf))
    got = index.best_raw(q, WEIGHTS, cap)
    if np.isinf(perf[j]):
        assert got == (np.inf, np.inf, -1, d.min(), -1)
    else:
        assert got == (perf[j], d[j], j, d.min(), groups[j])
