"""Region trees (split rule, tiling) and the interest model's choice of goal and strategy, under
the ``memory`` measure (the first version's); ``test_progress_measures`` has ``sgim-acts``."""

from __future__ import annotations

import numpy as np
import pytest

from worker.learners.config import LearnerConfig
from worker.learners.interest_model import InterestModel
from worker.learners.interest_tree import GOAL, OUTCOME, RegionTree, choose_cut
from worker.world.spaces import SPACES


def tree_2d() -> RegionTree:
    return RegionTree(2, 2, window=20, threshold=50, min_width=1e-3, progress="memory")


def test_a_region_splits_past_50_points_along_the_dimension_of_largest_interest_gap():
    rng = np.random.default_rng(0)
    tree = tree_2d()
    pts = rng.random((51, 2))
    interest = (pts[:, 1] > 0.5).astype(float)  # interest changes along y only
    for k in range(50):
        _, children = tree.add(pts[k], interest[k], 0, (GOAL, OUTCOME)[k % 2])
        assert children is None  # 50 points: not more than the threshold yet
    _, children = tree.add(pts[50], interest[50], 1, GOAL)
    assert children is not None
    left, right = children
    root = tree.root
    assert root.dim == 1
    assert root.cut == pytest.approx(np.median(pts[:, 1]))
    # The children tile the parent: same bounds but along the cut, where they meet.
    np.testing.assert_array_equal(left.lo, root.lo)
    np.testing.assert_array_equal(right.hi, root.hi)
    assert left.hi[1] == right.lo[1] == root.cut
    assert left.hi[0] == root.hi[0] and right.lo[0] == root.lo[0]
    # Points below the cut went left, the others right, in order.
    below = pts[:, 1] < root.cut
    np.testing.assert_array_equal(np.array(left.coords), pts[below])
    np.testing.assert_array_equal(np.array(right.coords), pts[~below])
    assert left.n_points + right.n_points == 51
    assert [leaf for leaf in tree.leaves()] == [left, right]


def test_cut_ties_go_to_the_lowest_dimension_and_thin_sides_are_refused():
    coords = np.array([[0.1, 0.1], [0.2, 0.2], [0.3, 0.3], [0.4, 0.4]])
    interests = np.array([0.0, 0.0, 1.0, 1.0])
    lo, hi = np.zeros(2), np.ones(2)
    assert choose_cut(coords, interests, lo, hi, 1e-3) == (0, pytest.approx(0.25))
    # A side under the minimum width along x: only y may be cut.
    thin = coords.copy()
    thin[:, 0] = [0.0, 0.0001, 0.0002, 0.0003]
    assert choose_cut(thin, interests, lo, hi, 1e-3)[0] == 1
    # All points equal: no cut leaves both sides non-empty.
    same = np.full((60, 2), 0.5)
    assert choose_cut(same, np.arange(60.0), lo, hi, 1e-3) is None


def test_region_interest_is_the_mean_of_the_last_points_of_each_strategy():
    tree = tree_2d()
    for v in range(30):  # goals and outcomes alike
        tree.add(np.array([0.5, 0.5]), float(v), 0, (GOAL, OUTCOME)[v % 3 == 0])
    tree.add(np.array([0.5, 0.5]), 100.0, 1, OUTCOME)
    leaf = tree.root
    assert leaf.interest(0) == pytest.approx(np.mean(np.arange(10, 30)))
    assert leaf.interest(1) == pytest.approx(100.0)


def only_mode(mode: int, progress: str = "memory") -> LearnerConfig:
    p = [0.0, 0.0, 0.0]
    p[mode - 1] = 1.0
    return LearnerConfig(p_mode1=p[0], p_mode2=p[1], p_mode3=p[2], progress=progress)


def test_mode_2_picks_leaves_in_proportion_to_interest():
    model = InterestModel(SPACES, ("policy", "procedure"), (1.0, 1.0), only_mode(2))
    model.add(0, np.array([0.5, 0.5, 0.5]), 3.0, 0, OUTCOME)  # Omega0 root, policy: 3
    model.add(5, np.array([0.2, 0.7]), 1.0, 1, GOAL)  # Omega5 root, procedure: 1
    rng = np.random.default_rng(123)
    choices = [model.choose(rng) for _ in range(4000)]
    picks = np.array([(c.space, c.strategy) for c in choices])
    share = np.mean((picks[:, 0] == 0) & (picks[:, 1] == 0))
    assert abs(share - 0.75) < 4 * np.sqrt(0.75 * 0.25 / 4000)
    assert {tuple(p) for p in picks.tolist()} == {(0, 0), (5, 1)}
    assert all(c.mode == 2 and np.all((c.goal >= 0) & (c.goal <= 1)) for c in choices)


def test_mode_2_is_uniform_when_all_interests_are_zero():
    model = InterestModel(SPACES, ("policy",), (1.0,), only_mode(2))
    rng = np.random.default_rng(5)
    spaces = np.array([model.choose(rng).space for _ in range(3000)])
    counts = np.bincount(spaces, minlength=6)
    assert counts.min() > 400  # 500 expected each


def test_mode_3_targets_the_best_point_of_the_best_leaf():
    model = InterestModel(SPACES, ("policy", "procedure"), (1.0, 2.0), only_mode(3))
    model.add(3, np.array([0.2, 0.2, 0.2]), 1.0, 0, OUTCOME)
    model.add(4, np.array([0.9, 0.1, 0.5]), 4.0, 1, GOAL)  # interest 4 / K = 2
    model.add(4, np.array([0.1, 0.1, 0.5]), 1.0, 1, OUTCOME)  # leaf mean (2 + 0.5) / 2 = 1.25
    choice = model.choose(np.random.default_rng(0))
    assert (choice.mode, choice.space, choice.strategy) == (3, 4, 1)
    np.testing.assert_allclose(choice.goal, [0.9, 0.1, 0.5], atol=0.3)


def test_regions_report_raw_bounds_points_and_interest():
    model = InterestModel(SPACES, ("policy",), (1.0,), LearnerConfig(progress="memory"))
    rng = np.random.default_rng(0)
    for k in range(120):
        model.add(5, rng.random(2), float(rng.random()), 0, (GOAL, OUTCOME)[k % 2])
    regions = model.regions()
    assert set(regions) == {s.name for s in SPACES}
    leaves = regions["Omega5"]
    assert len(leaves) >= 2
    assert sum(r["points"] for r in leaves) == 120
    assert all(set(r["interest"]) == {"policy", "procedure"} for r in leaves)
    area = sum(np.prod(np.subtract(r["hi"], r["lo"])) for r in leaves)
    assert area == pytest.approx(4.0)  # the leaves tile [-1, 1]^2
    assert model.n_leaves == 6 - 1 + len(leaves)
