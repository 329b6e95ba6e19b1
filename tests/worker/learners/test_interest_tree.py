"""An interest tree's insert through its table of arrays is the kernel called with the arrays."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners import interest_tree as it


def _direct_insert(tree: it.RegionTree, x: np.ndarray, value: float, strategy: int, kind: int):
    """``RegionTree.insert`` with ``_insert`` handed the tree's seven arrays one by one."""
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
