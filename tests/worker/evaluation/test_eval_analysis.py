"""The policy-size analysis equals brute force exactly, ties included, and analyse's format."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers import analysis_reference as reference
from worker.evaluation.analysis import (
    analyse,
    analyse_readings,
    best_sizes,
    best_sizes_readings,
    policy_size_counts,
)
from worker.world.spaces import SPACES


def brute_sizes(outcomes, sizes, space, gamma, goals) -> np.ndarray:
    """Every goal against every entry; ties go to the smallest size (entries sorted by size)."""
    order = np.argsort(sizes, kind="stable")
    x, s = space.normalize(outcomes[order]), sizes[order]
    g = space.normalize(goals)
    dn = np.linalg.norm(g[:, None, :] - x[None, :, :], axis=2) / np.sqrt(space.dim)
    perf = dn * gamma ** s[None, :].astype(float)
    return s[np.argmin(perf, axis=1)]


def memory(rng: np.random.Generator, space, m: int, max_size: int = 10):
    """Clustered outcomes (random walks of prefixes), like a learner's, with sizes 1..max_size."""
    lengths = rng.integers(1, max_size + 1, size=m)
    sizes = np.concatenate([np.arange(1, k + 1) for k in lengths])[:m]
    walk = (
        rng.uniform(0.2, 0.8, (m, space.dim)) + rng.normal(0, 0.05, (m, space.dim)) * sizes[:, None]
    )
    return space.denormalize(np.clip(walk, 0, 1)), sizes


@pytest.mark.parametrize("space_index", [0, 2, 5])
@pytest.mark.parametrize("gamma", [1.2, 1.0, 0.8, 3.0])
def test_counts_equal_brute_force(space_index: int, gamma: float) -> None:
    space = SPACES[space_index]
    rng = np.random.default_rng(100 * space_index + int(gamma * 10))
    outcomes, sizes = memory(rng, space, 600)
    goals = rng.uniform(space.lo_array, space.hi_array, (3000, space.dim))
    expected = brute_sizes(outcomes, sizes, space, gamma, goals)
    np.testing.assert_array_equal(best_sizes(outcomes, sizes, space, gamma, goals), expected)
    counts = policy_size_counts(outcomes, sizes, space, gamma, goals)
    assert len(counts) == sizes.max() + 1 and counts[0] == 0
    np.testing.assert_array_equal(counts, np.bincount(expected, minlength=sizes.max() + 1))
    assert counts.sum() == len(goals)


def test_ties_go_to_the_smallest_size() -> None:
    space = SPACES[0]
    rng = np.random.default_rng(7)
    base = rng.uniform(space.lo_array, space.hi_array, (50, 3))
    # Each outcome reached by a size-3, a size-1 and a size-2 entry: with gamma = 1 all tie.
    outcomes = np.concatenate([base, base, base])
    sizes = np.repeat([3, 1, 2], 50)
    goals = np.concatenate([base, rng.uniform(space.lo_array, space.hi_array, (500, 3))])
    chosen = best_sizes(outcomes, sizes, space, 1.0, goals)
    np.testing.assert_array_equal(chosen, 1)
    np.testing.assert_array_equal(chosen, brute_sizes(outcomes, sizes, space, 1.0, goals))


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    m=st.integers(1, 120),
    gamma=st.sampled_from([1.0, 1.05, 1.2, 2.0, 0.9]),
    space_index=st.integers(0, 5),
)
def test_property_equals_brute_force(seed: int, m: int, gamma: float, space_index: int) -> None:
    space = SPACES[space_index]
    rng = np.random.default_rng(seed)
    outcomes, sizes = memory(rng, space, m, max_size=int(rng.integers(1, 11)))
    if rng.random() < 0.5:  # duplicated outcomes across sizes
        outcomes[m // 2 :] = outcomes[: m - m // 2]
    goals = rng.uniform(space.lo_array, space.hi_array, (300, space.dim))
    goals[:10] = outcomes[rng.integers(m, size=10)]  # exact hits
    expected = brute_sizes(outcomes, sizes, space, gamma, goals)
    np.testing.assert_array_equal(best_sizes(outcomes, sizes, space, gamma, goals), expected)


def test_analyse_format_and_empty_space() -> None:
    rng = np.random.default_rng(3)
    o0, s0 = memory(rng, SPACES[0], 300, max_size=6)
    o2, s2 = memory(rng, SPACES[2], 100, max_size=4)
    arrays = {0: (o0, s0), 2: (o2, s2), 1: (np.empty((0, 3)), np.empty(0, dtype=int))}
    result = analyse(arrays, SPACES, 1.2, 2000, np.random.default_rng(0), (0, 1, 2))
    assert result["gamma"] == 1.2 and result["goals"] == 2000
    assert list(result["spaces"]) == ["Omega0", "Omega1", "Omega2"]
    for hist in result["spaces"].values():
        assert hist["sizes"] == [1, 2, 3, 4, 5, 6]  # one size axis for every space
    assert result["spaces"]["Omega1"]["counts"] == [0] * 6
    assert sum(result["spaces"]["Omega0"]["counts"]) == 2000
    assert result["spaces"]["Omega2"]["counts"][4:] == [0, 0]
    # Same generator seed, same result; goals are those of rng.uniform in the space's bounds.
    again = analyse(arrays, SPACES, 1.2, 2000, np.random.default_rng(0), (0, 1, 2))
    assert again == result
    goals_rng = np.random.default_rng(0)
    goals0 = goals_rng.uniform(SPACES[0].lo_array, SPACES[0].hi_array, (2000, 3))
    expected = np.bincount(brute_sizes(o0, s0, SPACES[0], 1.2, goals0), minlength=7)[1:]
    assert result["spaces"]["Omega0"]["counts"] == expected.tolist()


def test_analyse_missing_space_and_bad_input() -> None:
    result = analyse({}, SPACES, 1.2, 10, np.random.default_rng(0), (0,), max_size=3)
    assert result["spaces"]["Omega0"] == {"sizes": [1, 2, 3], "counts": [0, 0, 0]}
    with pytest.raises(ValueError, match="rng"):
        analyse({}, SPACES, 1.2, 10, None)
    with pytest.raises(ValueError, match="gamma"):
        best_sizes(np.zeros((1, 3)), np.ones(1, dtype=int), SPACES[0], 0.0, np.zeros((1, 3)))
    with pytest.raises(ValueError, match="sizes"):
        best_sizes(np.zeros((2, 3)), np.ones(1, dtype=int), SPACES[0], 1.2, np.zeros((1, 3)))
    with pytest.raises(ValueError, match="goals_raw"):
        best_sizes(np.zeros((1, 3)), np.ones(1, dtype=int), SPACES[0], 1.2, np.zeros((1, 2)))


def learner_like_memory(rng: np.random.Generator, space, policies: int):
    """A learner's memory in miniature: each policy's prefixes as entries (sizes 1..k), clustered
    along random walks, with exact duplicates across sizes (a procedure re-executing a stored
    prefix reaches the same outcome)."""
    lengths = np.where(rng.random(policies) < 0.7, rng.integers(1, 6, policies), 10)
    sizes = np.concatenate([np.arange(1, k + 1) for k in lengths])
    start = rng.uniform(0.1, 0.9, (len(sizes), space.dim))
    walk = start + rng.normal(0, 0.08, (len(sizes), space.dim)) * np.sqrt(sizes)[:, None]
    outcomes = space.denormalize(np.clip(walk, 0, 1))
    dup = rng.random(len(sizes)) < 0.2
    outcomes[dup] = outcomes[rng.integers(0, len(sizes), dup.sum())]
    return outcomes, sizes


@pytest.mark.parametrize("space_index", [0, 2, 5])
@pytest.mark.parametrize("gamma", [1.2, 1.0, 0.9])
def test_the_same_answers_as_the_former_per_size_trees(space_index: int, gamma: float) -> None:
    """Thousands of entries and 20,000 goals (goals on entries included): every goal's size is
    the one the former implementation (scipy trees per size, kept as the oracle) chose."""
    space = SPACES[space_index]
    rng = np.random.default_rng(31 * space_index + int(10 * gamma))
    outcomes, sizes = learner_like_memory(rng, space, 1500)
    goals = rng.uniform(space.lo_array, space.hi_array, (20_000, space.dim))
    goals[:500] = outcomes[rng.integers(0, len(outcomes), 500)]
    expected = reference.best_sizes(outcomes, sizes, space, gamma, goals, workers=1)
    np.testing.assert_array_equal(best_sizes(outcomes, sizes, space, gamma, goals), expected)
    threaded = best_sizes(outcomes, sizes, space, gamma, goals, workers=2)  # split goals
    np.testing.assert_array_equal(threaded, expected)


def test_readings_of_several_gammas_equal_one_analysis_each() -> None:
    rng = np.random.default_rng(12)
    arrays = {i: learner_like_memory(rng, SPACES[i], 300) for i in (0, 1, 2)}
    readings = analyse_readings(arrays, SPACES, (1.2, 1.0), 5000, np.random.default_rng(4))
    for gamma, reading in zip((1.2, 1.0), readings, strict=True):
        assert reading == analyse(arrays, SPACES, gamma, 5000, np.random.default_rng(4))
    assert readings[0]["spaces"] != readings[1]["spaces"]  # two different readings
    chosen = best_sizes_readings(*arrays[0], SPACES[0], (1.2, 1.0, 1.2), arrays[0][0][:50])
    np.testing.assert_array_equal(chosen[0], chosen[2])
    with pytest.raises(ValueError, match="gamma"):
        analyse_readings(arrays, SPACES, (1.2, -1.0), 10, np.random.default_rng(0))
