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
    # The spec's weights, exp(-(d_j / d_k)^2), by hand: weighted least squares of y on (x, 1).
    w = np.exp(-((d / d[-1]) ** 2))
    X = np.column_stack((x[:, 0], np.ones(4)))
    beta = np.linalg.solve(X.T @ (w[:, None] * X), X.T @ (w * y[:, 0]))
    np.testing.assert_allclose(pred, [beta[1]], atol=1e-12)

    # And a case where equal weights would answer differently: the spec's weights are in use.
    x2 = np.array([[0.0], [0.5], [1.0]])
    y2 = np.array([[0.0], [0.0], [10.0]])
    d2 = x2[:, 0]
    pred2 = local_linear_regression(np.array([0.0]), x2, y2, d2, ridge=0.0)
    X2 = np.column_stack((x2[:, 0], np.ones(3)))
    w2 = np.exp(-((d2 / d2[-1]) ** 2))
    weighted = np.linalg.solve(X2.T @ (w2[:, None] * X2), X2.T @ (w2 * y2[:, 0]))[1]
    unweighted = np.linalg.lstsq(X2, y2[:, 0], rcond=None)[0][1]
    np.testing.assert_allclose(pred2, [weighted], atol=1e-12)
    assert abs(weighted - unweighted) > 0.1
