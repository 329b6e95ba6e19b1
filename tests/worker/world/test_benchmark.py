"""The benchmark grid matches docs/model.md, "Benchmark": 27,600 points, per-space counts,
bounds, shapes."""

import numpy as np
import pytest

from worker.world.benchmark import GRID_SHAPES, benchmark_points, grid
from worker.world.spaces import SPACES

EXPECTED = {
    "Omega0": 4000,
    "Omega1": 4000,
    "Omega2": 10000,
    "Omega3": 4000,
    "Omega4": 4000,
    "Omega5": 1600,
}


def test_total_and_per_space_counts() -> None:
    points = benchmark_points()
    assert sum(len(p) for p in points) == 27_600
    assert {s.name: len(p) for s, p in zip(SPACES, points, strict=True)} == EXPECTED
    for space, p in zip(SPACES, points, strict=True):
        assert p.shape == (EXPECTED[space.name], space.dim)


@pytest.mark.parametrize("space", SPACES, ids=lambda s: s.name)
def test_grid_extremes_and_axis_counts(space) -> None:
    points = benchmark_points()[space.index]
    np.testing.assert_array_equal(points.min(axis=0), space.lo_array)  # ends included
    np.testing.assert_array_equal(points.max(axis=0), space.hi_array)
    counts = tuple(len(np.unique(points[:, j])) for j in range(space.dim))
    assert counts == GRID_SHAPES[space.name]
    for j in range(space.dim):  # linearly spaced
        steps = np.diff(np.unique(points[:, j]))
        np.testing.assert_allclose(steps, steps[0])
    assert len(np.unique(points, axis=0)) == len(points)


def test_third_dimension_has_ten_points() -> None:
    for name in ("Omega0", "Omega1", "Omega3", "Omega4"):
        space = next(s for s in SPACES if s.name == name)
        points = benchmark_points()[space.index]
        assert len(np.unique(points[:, 2])) == 10
        assert len(np.unique(points[:, 0])) == len(np.unique(points[:, 1])) == 20
    omega0 = SPACES[0]
    assert omega0.lo[2] == -0.2  # the floor bounds z (world config)
    np.testing.assert_allclose(np.unique(benchmark_points()[0][:, 2]), np.linspace(-0.2, 1, 10))


def test_bad_shape_is_rejected() -> None:
    with pytest.raises(ValueError, match="axes"):
        grid(SPACES[0], (20, 20))
    with pytest.raises(ValueError, match="no grid"):
        benchmark_points(SPACES, {"Omega0": (2, 2, 2)})
