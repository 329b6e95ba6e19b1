"""Local linear regression recovers an exactly linear map."""

from __future__ import annotations

import numpy as np

from worker.learners.regression import local_linear_regression


def test_recovers_an_exactly_linear_map():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(3, 5))
    b = rng.normal(size=5)
    x = rng.random((10, 3))
    y = x @ A + b
    goal = np.array([0.4, 0.5, 0.6])
    d = np.sort(np.linalg.norm(x - goal, axis=1))
    exact = goal @ A + b
    np.testing.assert_allclose(local_linear_regression(goal, x, y, d, ridge=0.0), exact, atol=1e-10)
    # The default ridge only shrinks the slopes a little.
    np.testing.assert_allclose(local_linear_regression(goal, x, y, d), exact, atol=0.05)


def test_weights_favour_the_nearest():
    # y is 0 near the goal and 10 far away; not linear, so the fit leans on the near points.
    x = np.array([[0.0], [0.01], [0.02], [1.0]])
    y = np.array([[0.0], [0.0], [0.0], [10.0]])
    d = np.abs(x[:, 0] - 0.0)
    pred = local_linear_regression(np.array([0.0]), x, y, d, ridge=0.0)
    assert abs(pred[0]) < 1.0
