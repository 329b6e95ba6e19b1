"""The compiled searches answer exactly what scipy's cKDTree and numpy answered: the same
distances to the last bit and, among equal distances, the same points in the same order."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers.scipy_index import GroupedIndex as ScipyIndex
from worker.learners.nn import search as kd_search
from worker.learners.nn.index import GroupedIndex


def _points(rng: np.random.Generator, kind: int, n: int, dim: int) -> np.ndarray:
    if kind == 0:
        return rng.random((n, dim))
    if kind == 1:  # a coarse lattice: many exactly equal distances
        return rng.integers(0, 4, (n, dim)) / 4.0
    # exact duplicates, as a procedure re-executing a stored prefix makes them
    return np.repeat(rng.random((n // 5 + 1, dim)), 5, axis=0)[:n]


def _replica(tree, points, x, k, bound):
    nodes, splits, order, box = kd_search.tree_arrays(tree)
    s = nodes.shape[0] + 1
    fscr, iscr = np.empty((s, points.shape[1] + 2)), np.empty((s, 2), dtype=np.int64)
    d, j = np.empty(k), np.empty(k, dtype=np.int64)
    found = kd_search.tree_query(
        nodes, splits, order, 0, box, points, x, k, bound, fscr, iscr, d, j
    )
    return found, d, j


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    kind=st.integers(0, 2),
    n=st.integers(1, 300),
    dim=st.integers(1, 5),
    k=st.integers(1, 20),
    bound=st.sampled_from([np.inf, 0.5, 0.25, 0.0]),
)
def test_tree_query_is_scipy_query_bit_for_bit(seed, kind, n, dim, k, bound):
    rng = np.random.default_rng(seed)
    points = _points(rng, kind, n, dim)
    tree = kd_search.build_tree(points)
    for _ in range(10):
        x = rng.integers(0, 5, dim) / 4.0 if kind == 1 else rng.random(dim)
        want_d, want_j = tree.query(x, k=[*range(1, k + 1)], distance_upper_bound=bound)
        found, d, j = _replica(tree, points, x, k, bound)
        want_j = np.where(want_j >= tree.n, -1, want_j)
        np.testing.assert_array_equal(d, want_d)  # exact, not close
        np.testing.assert_array_equal(j, want_j)
        assert found == int((want_j >= 0).sum())


@pytest.mark.parametrize("dim", range(1, kd_search.MAX_DIM + 1))
def test_distance_sums_round_as_numpy_and_scipy_do(dim):
    """einsum's two-lane sum and the trees' sequential one differ in the last bit for some
    points: each compiled sum equals its model on every point."""
    rng = np.random.default_rng(dim)
    points = rng.random((4000, dim)) * 10.0 ** rng.uniform(-3, 1, (4000, 1))
    x = rng.random(dim)
    diff = points - x
    lanes = np.array([kd_search.sq_lanes(points, i, x) for i in range(len(points))])
    np.testing.assert_array_equal(lanes, np.einsum("ij,ij->i", diff, diff))
    tree = kd_search.build_tree(points)
    d, j = tree.query(x, k=len(points))
    seq = np.array([kd_search.sq_tree(points, i, x) for i in j])
    np.testing.assert_array_equal(np.sqrt(seq), d)


@settings(max_examples=100, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    dim=st.integers(1, kd_search.MAX_DIM),
    n=st.integers(1, 200),
    kind=st.integers(0, 2),
)
def test_scaled_sums_are_numpys_and_scipys_of_the_numpy_scaled_points(seed, dim, n, kind):
    """The searches' sums of raw points scaled as they read them (dimensions 2 to 4 written
    out, the others looped) are, to the last bit, ``einsum``'s two-lane sum and the trees'
    sequential one of the points scaled by numpy beforehand."""
    rng = np.random.default_rng(seed)
    lo = rng.normal(0.0, 2.0, dim)
    f = 1.0 / (rng.uniform(0.1, 10.0, dim) * np.sqrt(dim))
    raw = lo + _points(rng, kind, n, dim) * rng.uniform(0.5, 20.0)
    x = (raw[int(rng.integers(n))] - lo) * f + rng.normal(0.0, 0.1, dim) * (kind != 1)
    scaled = (raw - lo) * f
    diff = scaled - x
    lanes = np.array([kd_search.sq_lanes_s(raw, lo, f, i, x) for i in range(n)])
    assert lanes.tobytes() == np.einsum("ij,ij->i", diff, diff).tobytes()
    tree = np.array([kd_search.sq_tree_s(raw, lo, f, i, x) for i in range(n)])
    assert tree.tobytes() == np.array([kd_search.sq_tree(scaled, i, x) for i in range(n)]).tobytes()
    tree_d, tree_j = kd_search.build_tree(scaled).query(x, k=n)
    tree_j = np.atleast_1d(tree_j)
    assert np.sqrt(tree[tree_j]).tobytes() == np.atleast_1d(tree_d).tobytes()
    # the scans' forms with lo, f and x read once (_hoist): the same bits
    q = kd_search._hoist(lo, f, x)
    lanes_q = np.array([kd_search.sq_lanes_q(raw, lo, f, i, x, q) for i in range(n)])
    assert lanes_q.tobytes() == lanes.tobytes()
    tree_q = np.array([kd_search.sq_tree_q(raw, lo, f, i, x, q) for i in range(n)])
    assert tree_q.tobytes() == tree.tobytes()


def test_node_table_is_read_from_scipys_state():
    rng = np.random.default_rng(0)
    points = rng.random((500, 3))
    nodes, _, order, box = kd_search.tree_arrays(kd_search.build_tree(points))
    leaves = nodes[nodes[:, kd_search.SPLIT_DIM] == -1]
    # The leaves partition the point order, which is a permutation of the points.
    assert sorted(order.tolist()) == list(range(500))
    assert sum(int(b - a) for a, b in leaves[:, [kd_search.START, kd_search.END]]) == 500
    np.testing.assert_array_equal(box, [points.min(axis=0), points.max(axis=0)])
    inner = nodes[nodes[:, kd_search.SPLIT_DIM] >= 0]
    assert (inner[:, [kd_search.LESS, kd_search.GREATER]] > 0).all()


def test_index_refuses_a_dimension_its_sums_do_not_model():
    with pytest.raises(ValueError, match="dim"):
        GroupedIndex(kd_search.MAX_DIM + 1)


@settings(max_examples=100, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    kind=st.integers(0, 2),
    dim=st.integers(1, 5),
    batches=st.lists(st.integers(1, 40), min_size=1, max_size=30),
    min_tail=st.sampled_from([0, 5, 30]),
    fraction=st.sampled_from([0.0, 0.2, 2.0]),
    brute_group=st.sampled_from([0, 8, 1000]),
    gamma=st.sampled_from([1.2, 3.0]),  # 3: the probe rarely settles, the groups are searched
)
def test_index_answers_as_the_scipy_index_tie_for_tie(
    seed, kind, dim, batches, min_tail, fraction, brute_group, gamma
):
    rng = np.random.default_rng(seed)
    kw = {"big_fraction": fraction, "min_tail": min_tail, "brute_group": brute_group}
    new, old = GroupedIndex(dim, **kw), ScipyIndex(dim, **kw)
    joint_new = GroupedIndex(dim, grouped=False, **kw)
    joint_old = ScipyIndex(dim, grouped=False, **kw)
    weights = gamma ** np.arange(8)
    for m in batches:
        pts = _points(rng, kind, m, dim)
        grp = rng.integers(1, 6, m)
        for index in (new, old, joint_new, joint_old):
            index.add(pts, grp)
        x = rng.integers(0, 5, dim) / 4.0 if kind == 1 else rng.random(dim)
        assert new.nearest(x) == old.nearest(x)
        for cap in (None, int(rng.integers(1, 7))):
            assert new.best_raw(x, weights, cap)[:4] == old.best(x, weights, cap)
        g, k = int(rng.integers(1, 7)), int(rng.integers(1, 12))
        for a, b in zip(new.knn_raw(x, k, g), old.knn(x, k, g), strict=True):
            np.testing.assert_array_equal(a, b)
        queries = rng.random((3, dim))
        for bound in (np.inf, 0.3):
            np.testing.assert_array_equal(
                joint_new.nearest_rows(queries, bound), joint_old.nearest_rows(queries, bound)
            )
    queries = rng.random((10, dim))
    for a, b in zip(new.nearest_many(queries), old.nearest_many(queries), strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(new.best_many(queries, weights), old.best_many(queries, weights), strict=True):
        np.testing.assert_array_equal(a, b)


def _compare(new: GroupedIndex, old: ScipyIndex, rng, dim: int, weights: np.ndarray) -> None:
    x = rng.integers(0, 5, dim) / 4.0
    assert new.nearest(x) == old.nearest(x)
    for cap in (None, 3):
        assert new.best_raw(x, weights, cap)[:4] == old.best(x, weights, cap)
    for g in range(1, 6):
        for a, b in zip(new.knn_raw(x, 7, g), old.knn(x, 7, g), strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("brute_group", [0, 1000])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_ties_on_a_lattice_resolve_as_the_scipy_index(dim, brute_group):
    """A coarse lattice, steep weights (the first probe rarely settles a search, so the
    groups' own trees and scans are searched) and every level state: equal candidates
    everywhere, each resolved as before."""
    weights = 3.0 ** np.arange(8)
    for seed in range(10):
        rng = np.random.default_rng([seed, dim, brute_group])
        kw = {"big_fraction": 0.2, "min_tail": 5, "brute_group": brute_group}
        new, old = GroupedIndex(dim, **kw), ScipyIndex(dim, **kw)
        for _ in range(40):
            pts = rng.integers(0, 4, (20, dim)) / 4.0
            grp = rng.integers(1, 6, 20)
            new.add(pts, grp)
            old.add(pts, grp)
            _compare(new, old, rng, dim, weights)


def test_memory_distances_are_the_former_joint_index_distances():
    """``D`` from the spaces' own indexes equals, bit for bit, what the joint index of every
    space's padded outcomes answered (its schedule replayed), from the first iteration on."""
    from worker.learners.memory import EpisodicMemory
    from worker.world.spaces import N_SPACES, SPACES, TOTAL_DIM

    rng = np.random.default_rng(5)
    memory = EpisodicMemory(SPACES, 1.2, 13)
    joint = ScipyIndex(5, grouped=False)
    lo = np.concatenate([s.lo_array for s in SPACES])
    factor = np.concatenate([1 / ((s.hi_array - s.lo_array) * np.sqrt(s.dim)) for s in SPACES])
    for _ in range(700):
        n = int(rng.integers(1, 6))
        outcomes = rng.uniform(-1, 1, (n, TOTAL_DIM))
        outcomes[1:] = np.where(rng.random((n - 1, 1)) < 0.5, outcomes[:1], outcomes[1:])
        reached = rng.random((n, N_SPACES)) < 0.6
        reached[:, 0] = True
        scaled = (outcomes - lo) * factor
        spaces = [int(rng.integers(N_SPACES)), *np.flatnonzero(reached[-1]).tolist()]
        points = [rng.uniform(-1, 1, SPACES[i].dim) for i in spaces]
        queries = np.zeros((len(spaces), 5))
        for row, (i, p) in enumerate(zip(spaces, points, strict=True)):
            queries[row, : SPACES[i].dim] = memory.metric(i).scale(p)
            queries[row, -1] = 10.0 * i
        want = np.minimum(joint.nearest_rows(queries, bound=1.0 + 1e-9), 1.0)
        np.testing.assert_array_equal(memory.distances(spaces, points), want)
        memory.add(rng.uniform(-1, 1, (n, 13)), outcomes, reached)
        for i in range(N_SPACES):
            rows = np.flatnonzero(reached[:, i])
            block = np.zeros((rows.size, 5))
            block[:, : SPACES[i].dim] = scaled[rows, SPACES[i].slice]
            block[:, -1] = 10.0 * i
            joint.add(block, rows + 1)


@settings(max_examples=200, deadline=None)
@given(
    values=st.lists(
        st.sampled_from([0.0, 0.25, 0.5, 1.0, np.inf, np.nan]) | st.floats(0, 2), max_size=60
    ),
    k=st.integers(1, 12),
)
def test_the_kept_candidates_are_the_first_of_a_stable_sort(values, k):
    """``forest_knn`` keeps, of the candidates in their listed order, the first ``k`` of
    numpy's stable sort, ties and NaNs (last) included."""
    d = np.array(values, dtype=float)
    out_d, out_j = np.empty(k), np.empty(k, dtype=np.int64)
    c = 0
    for j, v in enumerate(d):
        c = kd_search._keep_first(out_d, out_j, c, v, j)
    want = np.argsort(d, kind="mergesort")[:k]
    assert out_j[:c].tolist() == want.tolist()
    assert out_d[:c].tobytes() == d[want].tobytes()
