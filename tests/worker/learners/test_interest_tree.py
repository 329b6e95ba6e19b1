"""An interest tree's insert through its table of arrays is the kernel called with the arrays."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners import interest_tree as it
from worker.learners.buffers import RowBuffer


def _direct_insert(tree: it.RegionTree, x: np.ndarray, value: float, strategy: int, kind: int):
    """``RegionTree.insert`` with ``_insert`` handed the tree's ten arrays one by one."""
    points, own = tree._points, tree._own
    k, r = points.n, own.n
    if k == points.cap:
        points.reserve(1)
    if r == own.cap:
        own.reserve(1)
    tree.bind()
    p, a = tree._points.arrays, tree._nodes.arrays
    leaf, due = it._insert(
        x,
        it.NORMALIZED,
        value,
        strategy,
        kind,
        k,
        -1 - r,
        own.arrays[0],
        p[0],
        p[1],
        p[2],
        p[3],
        a[2],
        a[3],
        tree._floors.arrays[0],
        tree._floors.arrays[1],
        tree._scratch,
        tree._no_table,
        tree.measure,
        tree.window,
        tree.threshold,
    )
    points.n, own.n = k + 1, r + 1
    return leaf, (tree._split(leaf) if due else None)


def _assert_same_nodes(a: it.RegionTree, b: it.RegionTree) -> None:
    """The two trees' node and floor rows, as filled, bit for bit."""
    m, f = a._nodes.n, a._floors.n
    assert (m, f) == (b._nodes.n, b._floors.n)
    for u, v in zip(a._nodes.arrays, b._nodes.arrays, strict=True):
        assert u[:m].tobytes() == v[:m].tobytes()
    for u, v in zip(a._floors.arrays, b._floors.arrays, strict=True):
        assert u[:f].tobytes() == v[:f].tobytes()


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    dim=st.integers(1, 4),
    progress=st.sampled_from(["sgim-acts", "memory"]),
    n=st.integers(1, 300),
)
def test_the_table_path_inserts_what_the_direct_call_does(seed, dim, progress, n):
    rng = np.random.default_rng(seed)
    trees = [
        it.RegionTree(dim, 2, window=5, threshold=6, min_width=0.0, progress=progress)
        for _ in range(2)
    ]
    for i in range(n):
        x = rng.random(dim) if i % 5 else np.full(dim, 0.5)  # repeated points: floors
        value, strategy, kind = float(rng.random()), int(rng.integers(2)), int(rng.integers(2))
        assert trees[0].insert(x, value, strategy, kind) == _direct_insert(
            trees[1], x, value, strategy, kind
        )
    a, b = trees[0], trees[1]
    assert (a._points.n, a._nodes.n) == (b._points.n, b._nodes.n)
    for u, v in zip(a._points.arrays, b._points.arrays, strict=True):
        assert u[: a._points.n].tobytes() == v[: b._points.n].tobytes()
    assert a.own[: a.n_own].tobytes() == b.own[: b.n_own].tobytes()
    _assert_same_nodes(a, b)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    dim=st.integers(1, 3),
    n_strategies=st.integers(1, 3),
    progress=st.sampled_from(["sgim-acts", "memory"]),
    n=st.integers(0, 400),
)
def test_a_leafs_points_are_those_whose_descent_ends_there_in_arrival_order(
    seed, dim, n_strategies, progress, n
):
    """A leaf lists its points by merging its series' lists (``_point_ids``): the reference is
    each point's descent from the root, which puts it where its insert and every split since
    did (a cut sends ``x[dim] < cut`` left)."""
    rng = np.random.default_rng(seed)
    tree = it.RegionTree(dim, n_strategies, window=4, threshold=5, min_width=0.0, progress=progress)
    for i in range(n):
        x = rng.random(dim) if i % 4 else np.full(dim, 0.25)
        tree.insert(x, float(rng.random()), int(rng.integers(n_strategies)), int(rng.integers(2)))
    where = [it._descend(tree.coords[k], tree.nodes, tree.cuts) for k in range(n)]
    leaves = list(tree.leaf_nodes())
    assert sum(int(tree.nodes[leaf, it.COUNT]) for leaf in leaves) == n
    expected_prev = np.full(n, -1, np.int32)
    for leaf in leaves:
        ids = [k for k in range(n) if where[k] == leaf]
        assert tree.point_ids(leaf).tolist() == ids
        expected_prev[ids[1:]] = ids[:-1]
    got = it.leaf_prev(tree.nodes, tree._nodes.n, tree.prev, n)
    assert got.tolist() == expected_prev.tolist()


def test_a_tree_takes_at_most_max_strategies_strategies():
    """A point's series, ``2 * strategy + kind``, is one int8."""
    it.RegionTree(1, it.MAX_STRATEGIES, window=2, threshold=4, min_width=0.0, progress="memory")
    for n_strategies in (0, it.MAX_STRATEGIES + 1):
        with pytest.raises(ValueError, match="strategies"):
            it.RegionTree(1, n_strategies, window=2, threshold=4, min_width=0.0, progress="memory")


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    dim=st.integers(1, 3),
    progress=st.sampled_from(["sgim-acts", "memory"]),
    n=st.integers(1, 400),
)
def test_a_tree_of_source_rows_is_the_tree_of_their_copies(seed, dim, progress, n):
    """Points kept as rows of a growing source (``insert_row``: an episodic memory's outcome
    rows) make the tree that the same raw points given by value make: the same leaves, cuts,
    floors, interests and aims, bit for bit; only the coordinates' storage differs."""
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-2.0, 0.0, dim)
    bounds = np.stack([lo, rng.uniform(0.5, 3.0, dim)])
    source = RowBuffer((dim,))
    by_row, by_value = (
        it.RegionTree(dim, 2, window=4, threshold=5, min_width=1e-3, progress=progress)
        for _ in range(2)
    )
    by_row.attach(source, bounds)
    table_a, table_b = np.zeros((1, 2)), np.zeros((1, 2))
    for i in range(n):
        raw = lo + rng.random(dim) * bounds[1] * 1.2 - 0.1  # some out of the box: clipped
        if i % 7 == 0:
            raw[:] = lo  # a resting value: equal points, floors
        source.extend(raw[None])  # the source grows (and reallocates) as the points arrive
        value, strategy = float(rng.random()), int(rng.integers(2))
        if i % 3 == 0:  # a goal: coordinates of its own in both trees
            g = rng.random(dim)
            assert by_row.insert(g, value, strategy, it.GOAL, table_a) == by_value.insert(
                g, value, strategy, it.GOAL, table_b
            )
        assert by_row.insert_row(len(source) - 1, value, strategy, it.OUTCOME, table_a) == (
            by_value.insert(raw, value, strategy, it.OUTCOME, table_b, bounds)
        )
    assert by_row.coords.tobytes() == by_value.coords.tobytes()
    assert by_row.n_own == by_row.n_points - n < by_value.n_own == by_value.n_points
    _assert_same_nodes(by_row, by_value)
    for leaf in by_row.leaf_nodes():
        for s in range(2):
            k = by_row.best_index(leaf, s)
            assert k == by_value.best_index(leaf, s)
            if k >= 0:
                noise = rng.normal(0.0, 0.05, dim)
                assert by_row.aim(leaf, k, noise.copy()).tobytes() == (
                    by_value.aim(leaf, k, noise.copy()).tobytes()
                )


def test_a_row_the_source_does_not_hold_is_refused():
    tree = it.RegionTree(1, 1, window=2, threshold=4, min_width=0.0, progress="memory")
    with pytest.raises(IndexError, match="no source row 0"):
        tree.insert_row(0, 1.0, 0, it.OUTCOME)
    source = RowBuffer((1,))
    source.extend(np.zeros((2, 1)))
    tree.attach(source, np.array([[0.0], [1.0]]))
    tree.insert_row(1, 1.0, 0, it.OUTCOME)
    with pytest.raises(IndexError, match="no source row 2"):
        tree.insert_row(2, 1.0, 0, it.OUTCOME)
    assert tree.n_points == 1
