"""The evaluation: hand-built memories with known distances, and incremental == brute force."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.evaluation.curves import Curves, Evaluator
from worker.settings import EvaluationConfig
from worker.world.benchmark import benchmark_points
from worker.world.spaces import SPACES


def brute_force(outcomes_by_space: dict[int, np.ndarray], unreached: float = 5.0) -> np.ndarray:
    errors = np.full(len(SPACES), unreached)
    for i, points in enumerate(benchmark_points()):
        outcomes = outcomes_by_space.get(i)
        if outcomes is not None and len(outcomes):
            d = np.linalg.norm(points[:, None, :] - outcomes[None, :, :], axis=2)
            errors[i] = d.min(axis=1).mean()
    return errors


def test_empty_memory_scores_unreached_everywhere() -> None:
    np.testing.assert_array_equal(Evaluator().evaluate(), np.full(6, 5.0))
    config = EvaluationConfig(unreached_error=2.5)
    np.testing.assert_array_equal(Evaluator(config=config).evaluate(), np.full(6, 2.5))


def test_hand_built_memory_known_distances() -> None:
    evaluator = Evaluator()
    omega5 = SPACES[5]
    # One outcome at the centre of Omega5: the mean distance from the 40x40 grid to the origin.
    evaluator.add(5, np.zeros((1, 2)))
    axis = np.linspace(-1, 1, 40)
    expected5 = np.hypot(*np.meshgrid(axis, axis)).mean()
    # Omega0: every benchmark point itself is in memory, so the error is exactly 0.
    evaluator.add(0, benchmark_points()[0])
    errors = evaluator.evaluate()
    assert errors[5] == pytest.approx(expected5, rel=1e-12)
    assert errors[0] == 0.0
    np.testing.assert_array_equal(errors[[1, 2, 3, 4]], 5.0)  # unreached spaces
    assert omega5.dim == 2
    # Adding the corners of Omega5: corners are now at distance 0, others may improve.
    evaluator.add(5, np.array([[-1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [1.0, -1.0]]))
    after = evaluator.evaluate()[5]
    grid = benchmark_points()[5]
    cands = np.array([[0, 0], [-1, -1], [1, 1], [-1, 1], [1, -1]], dtype=float)
    expected = np.linalg.norm(grid[:, None] - cands[None], axis=2).min(axis=1).mean()
    assert after == pytest.approx(expected, rel=1e-12)
    assert after < errors[5]


def test_global_is_mean_of_six() -> None:
    evaluator = Evaluator()
    evaluator.add(0, np.zeros((1, 3)))
    curves = Curves()
    curves.append(0, Evaluator().evaluate())
    curves.append(10, evaluator.evaluate())
    data = curves.to_dict()
    assert data["iterations"] == [0, 10]
    assert data["global"][0] == 5.0
    per_space = np.array([data["spaces"][s.name][1] for s in SPACES])
    assert data["global"][1] == pytest.approx(per_space.mean())
    assert data["global"][1] == pytest.approx((5 * 5 + per_space[0]) / 6)
    again = Curves.from_json(json.dumps(data))
    assert again.to_dict() == data


def test_curves_reject_bad_input() -> None:
    curves = Curves()
    curves.append(10, np.ones(6))
    with pytest.raises(ValueError, match="after"):
        curves.append(10, np.ones(6))
    with pytest.raises(ValueError, match="shape"):
        curves.append(20, np.ones(5))


def test_add_rejects_bad_outcomes() -> None:
    evaluator = Evaluator()
    with pytest.raises(ValueError, match="space_index"):
        evaluator.add(6, np.zeros((1, 3)))
    with pytest.raises(ValueError, match="shape"):
        evaluator.add(2, np.zeros((1, 3)))
    with pytest.raises(ValueError, match="finite"):
        evaluator.add(0, np.full((1, 3), np.nan))
    evaluator.add(0, np.zeros((0, 3)))  # nothing new: still unreached
    assert evaluator.evaluate()[0] == 5.0


batches = st.lists(
    st.tuples(
        st.integers(0, 5),  # space
        st.integers(0, 40),  # outcomes in this batch
        st.booleans(),  # evaluate after this batch
    ),
    min_size=1,
    max_size=8,
)


@settings(max_examples=25, deadline=None)
@given(batches=batches, seed=st.integers(0, 2**32 - 1))
def test_incremental_equals_brute_force(batches, seed) -> None:
    rng = np.random.default_rng(seed)
    evaluator = Evaluator()
    memory: dict[int, list[np.ndarray]] = {}
    for space_index, k, check in batches:
        space = SPACES[space_index]
        # Outcomes inside and a little outside the bounds, and some exactly on grid points.
        new = rng.uniform(space.lo_array - 0.1, space.hi_array + 0.1, size=(k, space.dim))
        if k and rng.random() < 0.3:
            grid = benchmark_points()[space_index]
            new[0] = grid[rng.integers(len(grid))]
        evaluator.add(space_index, new)
        memory.setdefault(space_index, []).append(new)
        if check:
            expected = brute_force({i: np.concatenate(v) for i, v in memory.items()})
            np.testing.assert_allclose(evaluator.evaluate(), expected, rtol=1e-12, atol=1e-15)
    expected = brute_force({i: np.concatenate(v) for i, v in memory.items()})
    np.testing.assert_allclose(evaluator.evaluate(), expected, rtol=1e-12, atol=1e-15)
