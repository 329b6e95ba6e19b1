"""Local linear regression (docs/model.md, "Building blocks"; paper: local optimization).

Fit ``y = A x + b`` on the ``k`` nearest candidates with weights ``w_j = exp(-(d_j / d_k)^2)``
by weighted least squares with a ridge, and predict ``y`` at the goal.

Choices where the spec is silent: ``x`` is centred at the goal (``x - goal``), so the prediction is
the intercept ``b`` and the ridge applies to ``A`` only -- a ridge on the intercept would pull
every prediction towards 0, which has no meaning for policy parameters. ``x`` is in normalized
units (``[0, 1]`` per component) so that the ridge weighs every space alike.

The normal equations ``(D^T W D + ridge) beta = D^T W y`` are formed and solved by a compiled
loop of our own in a fixed order (Cholesky; a pseudo-inverse when the system is singular, which
needs ``ridge = 0`` and degenerate neighbours) with our own ``exp``: BLAS, LAPACK and numpy's
``np.exp`` pick their kernels per CPU and would make the run depend on the machine
(``worker/numerics``). The answer agrees with ``np.linalg.solve``'s to ~1e-15 on ordinary inputs
(``tests/worker/learners/test_regression.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from worker.numerics.elementary import exp
from worker.numerics.symmetric_solve import cholesky_last_row, pseudo_inverse_last_row


def local_linear_regression(
    goal: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    distances: np.ndarray,
    *,
    ridge: float = 1e-3,
    floor: float = 1e-12,
) -> np.ndarray:
    """Predict ``y`` at ``goal`` from neighbours ``x (m, d)``, ``y (m, q)`` at ``distances
    (m,)`` ascending (the last is ``d_k``). Returns ``(q,)``."""
    out = np.empty(y.shape[1])
    _predict(
        np.ascontiguousarray(goal, dtype=np.float64),
        np.ascontiguousarray(x, dtype=np.float64),
        np.ascontiguousarray(y, dtype=np.float64),
        np.ascontiguousarray(distances, dtype=np.float64),
        float(ridge),
        float(floor),
        out,
    )
    return out


def perturbed_prediction(
    goal: np.ndarray,
    x: np.ndarray,
    lo: np.ndarray,
    width: np.ndarray,
    y: np.ndarray,
    distances: np.ndarray,
    noise: np.ndarray,
    low: float,
    high: float,
    *,
    ridge: float = 1e-3,
    floor: float = 1e-12,
) -> np.ndarray:
    """A strategy's local optimization in one compiled call: the prediction of
    ``local_linear_regression`` from raw ``goal`` and neighbours ``x`` normalized in the call
    (``(raw - lo) / width``, as ``Metric.normalize``), plus ``noise (q,)``, clipped to
    ``[low, high]`` (as ``np.clip``); the same bits as those numpy steps around
    ``local_linear_regression``. Returns ``(q,)``."""
    out = np.empty(y.shape[1])
    _predict_perturbed(
        goal, x, lo, width, y, distances, float(ridge), float(floor), noise, low, high, out
    )
    return out


def gathered_prediction(
    goal: np.ndarray,
    points: np.ndarray,
    firsts: np.ndarray,
    prim_ids: np.ndarray,
    primitives: np.ndarray,
    positions: np.ndarray,
    size: int,
    lo: np.ndarray,
    width: np.ndarray,
    distances: np.ndarray,
    noise: np.ndarray,
    low: float,
    high: float,
    *,
    ridge: float = 1e-3,
    floor: float = 1e-12,
) -> np.ndarray:
    """``perturbed_prediction`` of the policy entries at ``positions`` (of one ``size``),
    gathered in the call: ``x`` their raw outcomes ``points[positions]``, ``y`` their policies
    flattened, ``primitives[prim_ids[firsts[j] + k]]`` for ``k < size``, ``firsts[j]`` where
    entry ``positions[j]``'s policy begins (``EpisodicMemory.entry_arrays`` and
    ``entry_starts``; as ``outcomes_at`` and ``policies`` gather them). The same
    bits as that call on those gathers, without making them in numpy first (a local policy
    optimization's most costly glue). Returns ``(size * P,)``."""
    out = np.empty(size * primitives.shape[1])
    _predict_gathered(
        goal,
        points,
        np.ascontiguousarray(firsts, dtype=np.int64),
        prim_ids,
        primitives,
        positions,
        size,
        lo,
        width,
        distances,
        float(ridge),
        float(floor),
        noise,
        low,
        high,
        out,
    )
    return out


@njit(cache=True)
def _predict_gathered(
    goal: np.ndarray,
    points: np.ndarray,
    firsts: np.ndarray,
    prim_ids: np.ndarray,
    primitives: np.ndarray,
    positions: np.ndarray,
    size: int,
    lo: np.ndarray,
    width: np.ndarray,
    distances: np.ndarray,
    ridge: float,
    floor: float,
    noise: np.ndarray,
    low: float,
    high: float,
    out: np.ndarray,
) -> None:
    m = positions.shape[0]
    d = points.shape[1]
    P = primitives.shape[1]
    x = np.empty((m, d))
    y = np.empty((m, size * P))
    for j in range(m):
        p = positions[j]
        for a in range(d):
            x[j, a] = points[p, a]
        first = firsts[j]
        for k in range(size):
            row = prim_ids[first + k]
            for c in range(P):
                y[j, k * P + c] = primitives[row, c]
    _predict_perturbed(goal, x, lo, width, y, distances, ridge, floor, noise, low, high, out)


@njit(cache=True)
def _predict_perturbed(
    goal: np.ndarray,
    x: np.ndarray,
    lo: np.ndarray,
    width: np.ndarray,
    y: np.ndarray,
    distances: np.ndarray,
    ridge: float,
    floor: float,
    noise: np.ndarray,
    low: float,
    high: float,
    out: np.ndarray,
) -> None:
    m, d = x.shape
    g = np.empty(d)
    for a in range(d):
        g[a] = (goal[a] - lo[a]) / width[a]
    xn = np.empty((m, d))
    for j in range(m):
        for a in range(d):
            xn[j, a] = (x[j, a] - lo[a]) / width[a]
    _predict(g, xn, y, distances, ridge, floor, out)
    for c in range(out.shape[0]):
        v = out[c] + noise[c]
        if v < low:  # np.clip: NaN stays NaN
            v = low
        elif v > high:
            v = high
        out[c] = v


@njit(cache=True)
def _predict(
    goal: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    distances: np.ndarray,
    ridge: float,
    floor: float,
    out: np.ndarray,
) -> None:
    """The normal equations in index order, then the intercept of their solution."""
    m, d = x.shape
    q = y.shape[1]
    n = d + 1
    dk = max(distances[m - 1], floor)
    weighted = np.empty((n, m))  # row a: design column a times the weights
    design = np.empty((m, n))
    for j in range(m):
        r = distances[j] / dk
        w = exp(-(r * r))
        for a in range(d):
            design[j, a] = x[j, a] - goal[a]
        design[j, d] = 1.0
        for a in range(n):
            weighted[a, j] = design[j, a] * w
    gram = np.empty((n, n))
    for a in range(n):
        for b in range(a + 1):
            s = 0.0
            for j in range(m):
                s += weighted[a, j] * design[j, b]
            gram[a, b] = s
            gram[b, a] = s
    for a in range(d):
        gram[a, a] += ridge
    rhs = np.empty((n, q))
    for a in range(n):
        for c in range(q):
            s = 0.0
            for j in range(m):
                s += weighted[a, j] * y[j, c]
            rhs[a, c] = s
    if not cholesky_last_row(gram, rhs, out):
        pseudo_inverse_last_row(gram, rhs, out)


def warm() -> None:
    """Compile (or load from numba's cache) the fits, as the optimizations call them."""
    rng = np.random.default_rng(0)
    local_linear_regression(rng.random(2), rng.random((5, 2)), rng.random((5, 3)), np.arange(5.0))
    perturbed_prediction(
        rng.random(2),
        rng.random((5, 2)),
        np.zeros(2),
        np.ones(2),
        rng.random((5, 3)),
        np.arange(5.0),
        rng.random(3),
        0.0,
        1.0,
    )
    gathered_prediction(
        rng.random(2),
        rng.random((6, 2)),
        np.arange(5, dtype=np.int64),
        np.arange(8, dtype=np.int32),
        rng.random((8, 3)),
        np.arange(5, dtype=np.int64),
        2,
        np.zeros(2),
        np.ones(2),
        np.arange(5.0),
        rng.random(6),
        -1.0,
        1.0,
    )
