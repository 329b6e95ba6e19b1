"""Local linear regression: recovers an exactly linear map, weighs as the model says, and gives the
answer of the numpy/LAPACK solve it replaced (our own compiled one, the same on every CPU)."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from worker.learners.regression import (
    gathered_prediction,
    local_linear_regression,
    perturbed_prediction,
)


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

    # And a case where equal weights would answer differently: the model's weights are in use.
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


def _numpy_reference(goal, x, y, distances, *, ridge=1e-3, floor=1e-12):
    """The regression as it was before our own solve: numpy, OpenBLAS and LAPACK. Kept as the
    statement of the answer the compiled loop must keep (to rounding)."""
    dk = max(float(distances[-1]), floor)
    w = np.exp(-((distances / dk) ** 2))
    m, d = x.shape
    design = np.empty((m, d + 1))
    design[:, :d] = x - goal
    design[:, d] = 1.0
    weighted = design.T * w
    gram = weighted @ design
    gram[np.arange(d), np.arange(d)] += ridge
    rhs = weighted @ y
    try:
        beta = np.linalg.solve(gram, rhs)
    except np.linalg.LinAlgError:
        beta = np.linalg.lstsq(gram, rhs, rcond=None)[0]
    return beta[d], np.linalg.cond(gram)


def _neighbours(seed: int, d: int, m: int, q: int):
    """An ordinary call: uniform candidates in normalized units, sorted by distance."""
    rng = np.random.default_rng(seed)
    goal = rng.random(d)
    x = rng.random((m, d))
    y = rng.uniform(-1.0, 1.0, (m, q))
    dist = np.sqrt(((x - goal) ** 2).sum(axis=1))
    order = np.argsort(dist, kind="stable")
    return goal, x[order], y[order], dist[order]


@given(
    seed=st.integers(0, 2**32 - 1),
    d=st.integers(1, 4),
    extra=st.integers(3, 16),
    q=st.integers(1, 40),
    ridge=st.sampled_from([1e-3, 3e-3, 1e-2, 1e-1]),
)
def test_agrees_with_the_numpy_solve_on_well_conditioned_inputs(seed, d, extra, q, ridge):
    goal, x, y, dist = _neighbours(seed, d, d + 1 + extra, q)
    want, cond = _numpy_reference(goal, x, y, dist, ridge=ridge)
    assume(cond < 1e5)  # well-conditioned: the two solves then agree to ~cond * eps
    got = local_linear_regression(goal, x, y, dist, ridge=ridge)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_agrees_with_the_numpy_solve_on_fixed_cases():
    # The learners' defaults: 10 neighbours, ridge 1e-3, the spaces' dimensions, 1..10 primitives.
    for seed, d, q in [(0, 2, 13), (1, 3, 26), (2, 4, 130), (3, 2, 4), (4, 4, 8), (5, 1, 13)]:
        goal, x, y, dist = _neighbours(seed, d, 10, q)
        want, _ = _numpy_reference(goal, x, y, dist)
        got = local_linear_regression(goal, x, y, dist)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # Distances that are all zero use the floor: every weight is exp(0) = 1.
    x = np.array([[0.5, 0.5]] * 3 + [[0.6, 0.5], [0.5, 0.6]])
    goal = np.array([0.5, 0.5])
    dist = np.zeros(5)
    y = np.arange(10.0).reshape(5, 2)
    np.testing.assert_allclose(
        local_linear_regression(goal, x, y, dist), _numpy_reference(goal, x, y, dist)[0], atol=1e-12
    )


def test_singular_system_gives_the_minimum_norm_answer():
    # ridge 0 and every candidate on one line: the Gram matrix is singular; numpy fell back to
    # lstsq (minimum norm), and so does our own solve (a Jacobi pseudo-inverse).
    x = np.array([[0.1, 0.1], [0.2, 0.2], [0.3, 0.3], [0.4, 0.4]])
    y = np.array([[1.0], [2.0], [3.0], [4.0]])
    goal = np.array([0.25, 0.25])
    dist = np.sqrt(((x - goal) ** 2).sum(axis=1))
    order = np.argsort(dist, kind="stable")
    x, y, dist = x[order], y[order], dist[order]
    want, _ = _numpy_reference(goal, x, y, dist, ridge=0.0)
    got = local_linear_regression(goal, x, y, dist, ridge=0.0)
    np.testing.assert_allclose(got, want, atol=1e-9)
    np.testing.assert_allclose(got, [2.5], atol=1e-9)  # on the line, y = 10 x_0


@settings(max_examples=150, deadline=None)
@given(
    st.integers(1, 4),  # outcome dimension
    st.integers(1, 12),  # neighbours
    st.integers(1, 26),  # predicted numbers
    st.integers(0, 2**32 - 1),
    st.sampled_from([(-1.0, 1.0), (0.0, 1.0)]),
    st.sampled_from([0.0, 1e-3]),
)
def test_the_perturbed_prediction_is_the_numpy_steps_around_the_fit(d, m, q, seed, bounds, ridge):
    """``perturbed_prediction`` (raw outcomes normalized, fit, noise, clip in one call) against
    the numpy steps it replaced around ``local_linear_regression``, bit for bit."""
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-1.0, 0.0, d)
    width = rng.uniform(0.5, 2.0, d)
    x = lo + rng.random((m, d)) * width
    goal = lo + rng.random(d) * width
    y = rng.uniform(-1.0, 1.0, (m, q))
    dist = np.sort(rng.random(m))
    noise = rng.normal(0.0, 0.3, q)
    low, high = bounds
    want = np.clip(
        local_linear_regression((goal - lo) / width, (x - lo) / width, y, dist, ridge=ridge)
        + noise,
        low,
        high,
    )
    got = perturbed_prediction(goal, x, lo, width, y, dist, noise, low, high, ridge=ridge)
    assert got.tobytes() == want.tobytes()


@settings(max_examples=150, deadline=None)
@given(
    st.integers(1, 4),  # outcome dimension
    st.integers(1, 12),  # neighbours
    st.integers(1, 5),  # the entries' size
    st.integers(1, 13),  # a primitive's parameters
    st.integers(0, 2**32 - 1),
    st.sampled_from([0.0, 1e-3]),
)
def test_the_gathered_prediction_is_the_perturbed_one_of_the_gathers(d, m, size, P, seed, ridge):
    """``gathered_prediction`` against ``perturbed_prediction`` of the same entries gathered in
    numpy first (their raw outcomes, their policies flattened), bit for bit."""
    rng = np.random.default_rng(seed)
    n, rows = 3 * m + 2, 40
    lo = rng.uniform(-1.0, 0.0, d)
    width = rng.uniform(0.5, 2.0, d)
    points = lo + rng.random((n + 5, d)) * width  # rows past n: a buffer's room
    primitives = rng.uniform(-1.0, 1.0, (rows, P))
    prim_ids = rng.integers(0, rows, 4 * n + size).astype(np.int32)
    starts = rng.integers(0, 3 * n, n + 5).astype(np.int32)
    positions = rng.choice(n, m, replace=False).astype(np.int64)
    goal = lo + rng.random(d) * width
    dist = np.sort(rng.random(m))
    noise = rng.normal(0.0, 0.3, size * P)
    gathered_ids = prim_ids[starts[positions][:, None] + np.arange(size)]
    y = primitives[gathered_ids].reshape(m, size * P)
    want = perturbed_prediction(
        goal, points[positions], lo, width, y, dist, noise, -1.0, 1.0, ridge=ridge
    )
    got = gathered_prediction(
        goal,
        points,
        starts[positions],
        prim_ids,
        primitives,
        positions,
        size,
        lo,
        width,
        dist,
        noise,
        -1.0,
        1.0,
        ridge=ridge,
    )
    assert got.tobytes() == want.tobytes()
