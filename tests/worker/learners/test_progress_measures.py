"""The two progress measures on hand-made points (docs/progress.md): a leaf's interest, the
split, mode 3, and the incremental interest table against a recomputation from the leaves'
points (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.config import LearnerConfig
from worker.learners.interest_model import InterestModel
from worker.learners.interest_tree import (
    GOAL,
    OUTCOME,
    RegionTree,
    choose_competence_cut,
    competence_interest,
    group_interests,
)
from worker.world.spaces import SPACES

MIDDLE = np.array([0.5, 0.5])


def tree(progress: str, n_strategies: int = 2, window: int = 20) -> RegionTree:
    return RegionTree(
        2, n_strategies, window=window, threshold=50, min_width=1e-3, progress=progress
    )


def model(progress: str, costs=(1.0, 1.0), **modes: float) -> InterestModel:
    p = {"p_mode1": 0.0, "p_mode2": 0.0, "p_mode3": 1.0, **modes}
    config = LearnerConfig(progress=progress, **p)
    return InterestModel(SPACES, ("policy", "procedure"), costs, config)


# -- leaf interest ---------------------------------------------------------------------------------


def test_the_worked_example():
    """Goal values -0.8, -0.6, -0.5, -0.3: lp = |-0.4 - (-0.7)| = 0.3; outcomes 0.02, 0.04:
    nov = 0.03; interest 0.33."""
    assert competence_interest([-0.8, -0.6, -0.5, -0.3], []) == pytest.approx(0.3)
    assert competence_interest([-0.8, -0.6, -0.5, -0.3], [0.02, 0.04]) == pytest.approx(0.33)
    t = tree("sgim-acts")
    for v in (-0.8, -0.6):
        t.add(MIDDLE, v, 0, GOAL)
    t.add(MIDDLE, 0.02, 0, OUTCOME)
    for v in (-0.5, -0.3):
        t.add(MIDDLE, v, 0, GOAL)
    t.add(MIDDLE, 0.04, 0, OUTCOME)
    t.add(MIDDLE, 9.0, 1, GOAL)  # the other strategy's points are its own series
    t.add(MIDDLE, 5.0, 1, GOAL)
    assert t.root.interest(0) == pytest.approx(0.33)
    assert t.root.interest(1) == pytest.approx(4.0)


def test_competence_progress_with_an_odd_count_and_few_points():
    assert competence_interest([], []) == 0.0
    assert competence_interest([-0.5], []) == 0.0  # under two goals: no progress yet
    assert competence_interest([-0.5], [0.1]) == pytest.approx(0.1)
    # h = 1: older half [-0.9], newer half [-0.6, -0.3] (mean -0.45)
    assert competence_interest([-0.9, -0.6, -0.3], []) == pytest.approx(0.45)
    # getting worse is progress too (its absolute value)
    assert competence_interest([-0.1, -0.1, -0.5, -0.5], []) == pytest.approx(0.4)


def test_sgim_acts_windows_are_per_strategy_and_kind():
    t = tree("sgim-acts", window=4)
    for v in (-1.0, -1.0, -1.0, -1.0, -0.2, -0.2):  # window: -1, -1, -0.2, -0.2
        t.add(MIDDLE, v, 0, GOAL)
    for v in range(10):  # outcomes of the same strategy do not push goals out of the window
        t.add(MIDDLE, float(v), 0, OUTCOME)  # window: 6, 7, 8, 9
    assert t.root.interest(0) == pytest.approx(0.8 + 7.5)
    assert t.root.interest(1) == 0.0


def test_memory_mixes_goals_and_outcomes_in_one_window():
    t = tree("memory", window=4)
    for v, kind in ((8.0, GOAL), (1.0, GOAL), (2.0, OUTCOME), (3.0, GOAL), (4.0, OUTCOME)):
        t.add(MIDDLE, v, 0, kind)
    assert t.root.interest(0) == pytest.approx(2.5)  # the last 4: 1, 2, 3, 4


@pytest.mark.parametrize("progress", ["memory", "sgim-acts"])
def test_values_enter_divided_by_the_strategys_cost(progress: str):
    m = model(progress, costs=(1.0, 4.0))
    for v in (-0.8, -0.4):
        m.add(5, MIDDLE, v, 1, GOAL)
    m.add(5, MIDDLE, 0.2, 1, OUTCOME)
    leaf = m.trees[5].root
    np.testing.assert_allclose(leaf.values, [-0.2, -0.1, 0.05])
    expected = {"memory": (-0.2 - 0.1 + 0.05) / 3, "sgim-acts": 0.1 + 0.05}[progress]
    assert m.table()[leaf.slot, 1] == pytest.approx(expected)
    assert m.table()[leaf.slot, 0] == 0.0


@settings(max_examples=80, deadline=None)
@given(
    rows=st.lists(
        st.tuples(
            st.floats(-1, 1),
            st.integers(0, 1),
            st.sampled_from((GOAL, OUTCOME)),
            st.lists(st.booleans(), min_size=3, max_size=3),
        ),
        min_size=1,
        max_size=120,
    ),
    window=st.integers(1, 25),
)
def test_group_interests_equal_the_scalar_formula(rows, window):
    """The compiled split's side interests have the bits of ``competence_interest`` on each
    group's points (the same sums in the same order)."""
    values = np.array([r[0] for r in rows])
    strategies = np.array([r[1] for r in rows], dtype=np.int8)
    kinds = np.array([r[2] for r in rows], dtype=np.int8)
    groups = np.array([r[3] for r in rows], dtype=bool)
    got = group_interests(values, strategies, kinds, groups, 2, window)
    for g in range(groups.shape[1]):
        want = 0.0
        for s in range(2):
            sel = groups[:, g] & (strategies == s)
            goals = values[sel & (kinds == GOAL)][-window:].tolist()
            outcomes = values[sel & (kinds == OUTCOME)][-window:].tolist()
            want += competence_interest(goals, outcomes)
        assert got[g] == want


# -- split -----------------------------------------------------------------------------------------


def test_sgim_acts_cuts_where_the_sides_competence_progress_differs_most():
    """Along x the two halves hold the same mix; along y the upper half's competence rises
    while the lower half's stays flat. The mean values are equal on both sides of both cuts,
    so the memory measure's rule would see no gap along y at all."""
    rng = np.random.default_rng(1)
    t = tree("sgim-acts", n_strategies=1)
    children = None
    for k in range(51):
        x, upper = rng.random(), k % 2 == 1
        y = 0.6 + 0.3 * rng.random() if upper else 0.1 + 0.3 * rng.random()
        # upper: -1 then 0 (progress); lower: alternating -1, 0 (none on average)
        v = (-1.0 if k < 26 else 0.0) if upper else (-1.0 if (k // 2) % 2 else 0.0)
        _, children = t.add(np.array([x, y]), v, 0, GOAL)
    assert children is not None
    assert t.root.dim == 1
    left, right = children
    assert left.interest(0) < right.interest(0)
    assert left.n_points + right.n_points == 51


def test_sgim_acts_cut_sides_sum_strategies_each_on_its_own_series():
    """Points alternate left, left, right, right along x, strategies alternate 0, 1. On the
    right, strategy 0 rises from -1 to 0 and strategy 1 falls from 0 to -1: per strategy each
    shows a progress of 1 (sum 2), while mixed into one series they would show none."""
    n = 52
    k = np.arange(n)
    right = k % 4 >= 2
    coords = np.column_stack(
        [np.where(right, 0.75, 0.25) + 0.001 * k / n, np.linspace(0.2, 0.8, n)[k * 7 % n]]
    )
    strategies = k % 2
    later = (k >= n // 2).astype(float)
    values = np.where(right, np.where(strategies == 0, later - 1.0, -later), -0.5)
    kinds = np.full(n, GOAL)
    lo, hi = np.zeros(2), np.ones(2)
    dim, cut = choose_competence_cut(coords, values, strategies, kinds, lo, hi, 1e-3, 2, 20)
    assert dim == 0
    assert cut == pytest.approx(np.median(coords[:, 0]))
    sides = np.column_stack([~right, right])
    left_i, right_i = group_interests(values, strategies, kinds, sides, 2, 20)
    assert left_i == 0.0 and right_i == pytest.approx(2.0)
    mixed = group_interests(values, np.zeros(n, dtype=int), kinds, sides, 1, 20)
    assert mixed[1] < 0.2


def test_sgim_acts_cut_ties_go_to_the_lowest_dimension_and_thin_sides_are_refused():
    coords = np.array([[0.1, 0.1], [0.2, 0.2], [0.3, 0.3], [0.4, 0.4]])
    values = np.array([0.0, 0.0, 1.0, 1.0])
    strategies = np.zeros(4, dtype=int)
    kinds = np.full(4, OUTCOME)
    lo, hi = np.zeros(2), np.ones(2)
    args = (strategies, kinds, lo, hi, 1e-3, 1, 20)
    assert choose_competence_cut(coords, values, *args) == (0, pytest.approx(0.25))
    thin = coords.copy()
    thin[:, 0] = [0.0, 0.0001, 0.0002, 0.0003]
    assert choose_competence_cut(thin, values, *args)[0] == 1
    same = np.full((4, 2), 0.5)
    assert choose_competence_cut(same, values, *args) is None


def test_a_leaf_that_cannot_be_cut_waits_for_more_points():
    t = tree("sgim-acts")
    for k in range(60):
        _, children = t.add(MIDDLE, -0.5, 0, (GOAL, OUTCOME)[k % 2])
        assert children is None
    added = 0
    while children is None and added < 61:  # tried again at each new point
        _, children = t.add(np.array([0.9, 0.9]), -0.5, 0, GOAL)
        added += 1
    # 60 at 0.5 and 59 at 0.9: the median is 0.5, nothing lies below it; one more and the
    # median is 0.7, between the two.
    assert added == 60
    assert t.root.cut == pytest.approx(0.7) and children[0].n_points == 60


# -- mode 3 ----------------------------------------------------------------------------------------


def test_sgim_acts_mode_3_aims_at_the_best_recent_outcome_of_the_best_leaf():
    m = model("sgim-acts", mode3_noise=0.0)
    m.add(4, np.array([0.3, 0.3, 0.3]), 0.4, 0, OUTCOME)  # Omega4, policy: 0.4
    m.add(5, np.array([0.1, 0.1]), 0.9, 1, OUTCOME)  # Omega5, procedure
    m.add(5, np.array([0.7, 0.2]), 0.9, 1, OUTCOME)  # as high, more recent: the one
    m.add(5, np.array([0.5, 0.5]), 0.3, 1, OUTCOME)  # nov = 0.7
    m.add(5, np.array([0.2, 0.8]), -5.0, 1, GOAL)  # goals are never aimed at
    choice = m.choose(np.random.default_rng(0))
    assert (choice.mode, choice.space, choice.strategy) == (3, 5, 1)
    np.testing.assert_array_equal(choice.goal, [0.7, 0.2])


def test_sgim_acts_mode_3_looks_only_at_the_last_window_outcomes():
    config = LearnerConfig(
        progress="sgim-acts", p_mode1=0, p_mode2=0, p_mode3=1, interest_window=3, mode3_noise=0
    )
    m = InterestModel(SPACES, ("policy",), (1.0,), config)
    m.add(5, np.array([0.9, 0.9]), 10.0, 0, OUTCOME)  # the best, but out of the window below
    for x in (0.1, 0.2, 0.3):
        m.add(5, np.array([x, 0.5]), x, 0, OUTCOME)
    np.testing.assert_array_equal(m.choose(np.random.default_rng(0)).goal, [0.3, 0.5])


def test_sgim_acts_mode_3_noise_is_clipped_to_the_leaf_and_uniform_without_outcomes():
    m = model("sgim-acts", mode3_noise=0.5)
    m.add(5, np.array([0.99, 0.01]), 0.5, 0, OUTCOME)
    rng = np.random.default_rng(2)
    goals = np.array([m.choose(rng).goal for _ in range(200)])
    assert goals.min() >= 0.0 and goals.max() <= 1.0
    assert (goals == 1.0).any() and (goals == 0.0).any()  # clipped, not redrawn
    # A leaf of the highest interest holding goals only (lp > 0): uniform in it.
    m = model("sgim-acts", mode3_noise=0.0)
    m.add(3, np.array([0.5, 0.5, 0.5]), -1.0, 0, GOAL)
    m.add(3, np.array([0.5, 0.5, 0.5]), 0.0, 0, GOAL)
    goals = np.array([m.choose(rng).goal for _ in range(300)])
    assert goals.std(axis=0).min() > 0.2  # spread over the unit cube (0.29 for uniform)


# -- the incremental table equals a recomputation from the leaves' points ------------------------

point = st.tuples(
    st.floats(0, 1),
    st.floats(0, 1),
    st.floats(-1, 1),
    st.integers(0, 1),
    st.sampled_from((GOAL, OUTCOME)),
)


def recomputed(leaf, progress: str, strategy: int, window: int) -> float:
    """A leaf's interest for ``strategy`` from its stored points alone."""
    values, strategies, kinds = leaf.values, leaf.strategies, leaf.kinds
    mine = strategies == strategy
    if progress == "memory":
        v = values[mine][-window:].tolist()
        return sum(v) / len(v) if v else 0.0
    goals = values[mine & (kinds == GOAL)][-window:].tolist()
    outcomes = values[mine & (kinds == OUTCOME)][-window:].tolist()
    return competence_interest(goals, outcomes)


@settings(max_examples=60, deadline=None)
@given(
    progress=st.sampled_from(["memory", "sgim-acts"]),
    window=st.integers(1, 25),
    points=st.lists(point, min_size=1, max_size=400),
)
def test_the_incremental_table_equals_a_recomputation(progress, window, points):
    config = LearnerConfig(progress=progress, interest_window=window, split_threshold=20)
    m = InterestModel(SPACES, ("policy", "procedure"), (1.0, 2.0), config)
    for x, y, v, s, kind in points:
        m.add(5, np.array([x, y]), v, s, kind)
    table = m.table()
    leaves = list(m.trees[5].leaves())
    assert sum(leaf.n_points for leaf in leaves) == len(points)
    slots = [leaf.slot for tree in m.trees for leaf in tree.leaves()]
    assert sorted(slots) == list(range(m.n_leaves))
    for leaf in leaves:
        assert np.all((leaf.coords >= leaf.lo) & (leaf.coords <= leaf.hi))
        for s in range(2):
            assert table[leaf.slot, s] == recomputed(leaf, progress, s, window)
