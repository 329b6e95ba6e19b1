"""Local linear regression (learners.md, "Building blocks"; paper: local optimization).

Fit ``y = A x + b`` on the ``k`` nearest candidates with weights ``w_j = exp(-(d_j / d_k)^2)``
by weighted least squares with a ridge, and predict ``y`` at the goal.

Choices where the spec is silent: ``x`` is centred at the goal (``x - goal``), so the prediction is
the intercept ``b`` and the ridge applies to ``A`` only -- a ridge on the intercept would pull
every prediction towards 0, which has no meaning for policy parameters. ``x`` is in normalized
units (``[0, 1]`` per component) so that the ridge weighs every space alike.
"""

from __future__ import annotations

import numpy as np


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
    dk = max(float(distances[-1]), floor)
    w = np.exp(-((distances / dk) ** 2))
    m, d = x.shape
    design = np.empty((m, d + 1))
    design[:, :d] = x - goal
    design[:, d] = 1.0
    weighted = design.T * w  # (d + 1, m)
    gram = weighted @ design
    gram[np.arange(d), np.arange(d)] += ridge
    rhs = weighted @ y
    try:
        beta = np.linalg.solve(gram, rhs)
    except np.linalg.LinAlgError:  # singular only with ridge = 0 and degenerate neighbours
        beta = np.linalg.lstsq(gram, rhs, rcond=None)[0]
    return beta[d]
