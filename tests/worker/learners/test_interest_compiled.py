"""The compiled interest trees against the Python ones they replaced
(``tests/helpers/interest_reference.py``): on random point sequences, with splits, cuts refused
and ties, the same table, the same leaves and the same choices, bit for bit (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers import interest_reference as reference
from worker.learners.config import LearnerConfig
from worker.learners.interest_model import InterestModel
from worker.learners.interest_tree import (
    FLOORED,
    GOAL,
    OUTCOME,
    RegionTree,
    _competence_cut,
    _median,
    choose_competence_cut,
)
from worker.world.spaces import SPACES

# Coordinates on a coarse grid (ties, repeated medians, cuts refused for thin sides) or free;
# values with repeats (ties in mode 3), 0 and the boundaries of the unit box.
# Outside the unit box and -0.0 too: the model clips every point first.
coordinate = st.one_of(
    st.sampled_from([0.0, 0.25, 0.5, 0.5005, 1.0, -0.0, -0.25, 1.25]), st.floats(0, 1)
)
value = st.one_of(st.sampled_from([0.0, -1.0, 0.5]), st.floats(-2, 2))
point = st.tuples(
    st.integers(0, len(SPACES) - 1),
    st.lists(coordinate, min_size=4, max_size=4),
    value,
    st.integers(0, 1),
    st.sampled_from((GOAL, OUTCOME)),
    st.booleans(),  # choose after this point
)


def _models(progress: str, window: int, threshold: int, seed: int):
    config = LearnerConfig(
        progress=progress,
        interest_window=window,
        split_threshold=threshold,
        p_mode1=0.1,
        p_mode2=0.5,
        p_mode3=0.4,
    )
    made = []
    for cls in (InterestModel, reference.InterestModel):
        made.append(
            (cls(SPACES, ("policy", "procedure"), (1.0, 2.0), config), np.random.default_rng(seed))
        )
    return made


@settings(max_examples=80, deadline=None)
@given(
    progress=st.sampled_from(["memory", "sgim-acts"]),
    window=st.integers(1, 8),
    threshold=st.integers(2, 12),
    seed=st.integers(0, 2**16),
    points=st.lists(point, min_size=1, max_size=300),
)
def test_the_compiled_model_is_the_python_one_bit_for_bit(
    progress, window, threshold, seed, points
):
    (new, new_rng), (old, old_rng) = _models(progress, window, threshold, seed)
    for space, xyz, v, s, kind, choose in points:
        x = np.array(xyz[: SPACES[space].dim])
        new.add(space, x, v, s, kind)
        old.add(space, x, v, s, kind)
        if choose:
            a, b = new.choose(new_rng), old.choose(old_rng)
            assert (a.mode, a.space, a.strategy) == (b.mode, b.space, b.strategy)
            assert a.goal.tobytes() == b.goal.tobytes()
    assert new.table().tobytes() == old.table().tobytes()
    assert new.regions() == old.regions()
    for t_new, t_old in zip(new.trees, old.trees, strict=True):
        leaves_new, leaves_old = list(t_new.leaves()), list(t_old.leaves())
        assert len(leaves_new) == len(leaves_old)
        for a, b in zip(leaves_new, leaves_old, strict=True):
            assert a.slot == b.slot
            assert a.ids.tolist() == list(b.ids)
            assert a.lo.tobytes() == b.lo.tobytes() and a.hi.tobytes() == b.hi.tobytes()
            for s in range(2):
                pa, pb = a.best_point(s), b.best_point(s)
                assert (pa is None and pb is None) or pa.tobytes() == pb.tobytes()


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.lists(coordinate, min_size=2, max_size=2),
            value,
            st.integers(0, 2),
            st.sampled_from((GOAL, OUTCOME)),
        ),
        min_size=3,
        max_size=60,
    ),
    st.integers(1, 10),
    st.sampled_from([0.0, 1e-3, 0.3]),
)
def test_the_compiled_competence_cut_is_the_definition(rows, window, min_width):
    coords = np.array([r[0] for r in rows])
    values = np.array([r[1] for r in rows])
    strategies = np.array([r[2] for r in rows], np.int8)
    kinds = np.array([r[3] for r in rows], np.int8)
    series = (2 * strategies + kinds).astype(np.int8)
    lo, hi = np.zeros(2), np.ones(2)
    expected = choose_competence_cut(
        coords, values, strategies, kinds, lo, hi, min_width, 3, window
    )
    ids = np.arange(len(rows))
    dim, cut = _competence_cut(ids, coords[ids], values, series, lo, hi, min_width, 3, window)
    if expected is None:
        assert dim == -1
    else:
        # The same number (bits, but for a zero's sign: np.median's partition and numba's
        # sort may order -0.0 and 0.0 differently; a cut at zero needs min_split_width 0, and
        # no comparison with a cut, nor a box bound in use, depends on the sign).
        assert int(dim) == expected[0]
        assert float(cut) == expected[1] and (cut == 0 or float(cut).hex() == expected[1].hex())


@given(st.lists(st.one_of(st.floats(0, 1), st.just(np.nan)), min_size=1, max_size=40))
def test_the_compiled_median_is_numpys(column):
    c = np.array(column)
    got, want = _median(c), float(np.median(c))
    assert got.hex() == want.hex() or (np.isnan(got) and np.isnan(want))


def test_a_leaf_of_equal_points_stays_one_leaf_and_keeps_every_point():
    tree = RegionTree(2, 2, window=3, threshold=4, min_width=1e-3, progress="sgim-acts")
    for i in range(30):
        leaf, children = tree.insert(np.array([0.5, 0.5]), float(i), i % 2, GOAL)
        assert children is None and leaf == 0
    assert tree.root.n_points == 30 and tree.root.ids.tolist() == list(range(30))
    # the last 3 goals of strategy 0 are 24, 26, 28: lp = |mean(26, 28) - 24| = 3
    assert tree.root.interest(0) == pytest.approx(3.0)


@pytest.mark.parametrize("progress", ["memory", "sgim-acts"])
def test_a_floored_leaf_is_cut_once_its_points_spread_as_the_python_one_is(progress):
    """Most points on one value (the leaf's cut refused, its floor kept), then spread points
    until a cut is allowed: the same leaves, splits and table as the Python trees."""
    (new, _), (old, _) = _models(progress, 5, 10, 0)
    rng = np.random.default_rng(3)
    floors = 0
    for i in range(400):
        x = np.array([0.25, 0.5, 0.75]) if i < 150 or i % 3 == 0 else rng.random(3)
        v = float(rng.normal())
        new.add(1, x, v, i % 2, i % 3 % 2)
        old.add(1, x, v, i % 2, i % 3 % 2)
        floors = max(floors, int(new.trees[1].nodes[: new.trees[1]._nodes.n, FLOORED].sum()))
    assert floors > 0  # the floor was kept for some leaf
    assert new.table().tobytes() == old.table().tobytes()
    assert [leaf.ids.tolist() for leaf in new.trees[1].leaves()] == [
        list(leaf.ids) for leaf in old.trees[1].leaves()
    ]
