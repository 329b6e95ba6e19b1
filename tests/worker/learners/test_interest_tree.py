"""An interest tree's insert through its table of arrays is the kernel called with the arrays."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners import interest_tree as it


def _direct_insert(tree: it.RegionTree, x: np.ndarray, value: float, strategy: int, kind: int):
    """``RegionTree.insert`` with ``_insert`` handed the tree's eight arrays one by one."""
    points = tree._points
    k = points.n
    if k == points.cap:
        points.reserve(1)
        tree.bind()
    p, a = tree._points.arrays, tree._nodes.arrays
    leaf, due = it._insert(
        x,
        it.NORMALIZED,
        value,
        strategy,
        kind,
        k,
        p[0],
        p[1],
        p[2],
        p[3],
        a[2],
        a[3],
        a[4],
        a[5],
        tree._no_table,
        tree.measure,
        tree.window,
        tree.threshold,
    )
    points.n = k + 1
    return leaf, (tree._split(leaf) if due else None)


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
    m = a._nodes.n
    for u, v in zip(a._nodes.arrays[:4], b._nodes.arrays[:4], strict=True):
        assert u[:m].tobytes() == v[:m].tobytes()
    floored = a.nodes[:m, it.FLOORED] != 0  # a floor is written once its node is floored
    for u, v in zip(a._nodes.arrays[4:], b._nodes.arrays[4:], strict=True):
        assert u[:m][floored].tobytes() == v[:m][floored].tobytes()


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
