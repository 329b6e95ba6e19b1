"""``kd_build.build`` makes scipy's trees: node table, splits, point order and box equal to
``cKDTree``'s (read by ``kd_search.tree_arrays``), bit for bit, on data with and without
duplicates (hypothesis), since the searches' tie order depends on them."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from worker.learners.nn import search as kd_search
from worker.learners.nn.build import LEAF_SIZE, build


def assert_same_tree(points: np.ndarray, leafsize: int = LEAF_SIZE) -> None:
    from scipy.spatial import cKDTree

    tree = cKDTree(points, leafsize=leafsize, balanced_tree=False, compact_nodes=False)
    want = kd_search.tree_arrays(tree)
    got = build(np.ascontiguousarray(points, dtype=float), leafsize)
    names = ("nodes", "splits", "order", "box")
    for name, a, b in zip(names, got, want, strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert a.tobytes() == b.tobytes(), name


# Values from a small set (ties, equal columns, a node of equal points) or free.
coarse = st.sampled_from([0.0, 0.1, 0.1 + 2**-50, 0.5, 1.0, -0.0, 3.0])
free = st.floats(-10, 10, allow_nan=False, allow_subnormal=False)


@settings(max_examples=300, deadline=None)
@given(
    # 2 to 4 dimensions, as the indexes have: with one, numpy's ``amin`` over a contiguous
    # column is a SIMD loop whose choice between equal zeros of either sign differs from the
    # strided one (the sign of a zero bound cannot change any distance, hence any answer).
    st.integers(2, 4).flatmap(
        lambda m: hnp.arrays(
            float, st.tuples(st.integers(1, 300), st.just(m)), elements=st.one_of(coarse, free)
        )
    ),
    st.sampled_from([1, 2, 16]),
)
def test_build_is_ckdtree(points: np.ndarray, leafsize: int) -> None:
    assert_same_tree(points, leafsize)


def test_build_is_ckdtree_on_the_shapes_the_memories_have() -> None:
    rng = np.random.default_rng(7)
    clustered = np.repeat(rng.random((300, 3)), rng.integers(1, 40, 300), axis=0)
    resting = np.concatenate([np.full((5000, 2), 0.25), rng.random((3000, 2))])
    for points in (rng.random((20_000, 4)), clustered, resting, np.zeros((100, 3))):
        assert_same_tree(points)


def test_build_refuses_points_that_are_not_finite() -> None:
    points = np.full((17, 2), 0.5)
    for bad in (np.nan, np.inf, -np.inf):
        points[3, 1] = bad
        with pytest.raises(ValueError, match="finite"):
            build(points, LEAF_SIZE)
