"""The distance a goal-driven episode attained (``d_att``): the least ``dn`` from the goal to the
outcomes of the episode's records reaching the goal's space (docs/progress.md).

Why compiled: a goal-driven learner needs it every iteration, and as numpy it is a fancy index,
``Metric.dn``'s five array operations, a reduction and two tests (~8 us), where the arithmetic is
a few dozen floating-point operations. ``attained_distance`` gives ``attained_reference``'s value
bit for bit: the same subtraction, division, squares, sum in component order (numpy's sum along
a row of fewer than 8 numbers adds them in order; wider spaces take the numpy path), square root
and division.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from worker.learners.distance import Metric

_IN_ORDER = 8  # numpy sums a row of fewer numbers than this in index order


def attained_distance(
    outcomes: np.ndarray,
    reached: np.ndarray,
    space: int,
    offset: int,
    goal: np.ndarray,
    metric: Metric,
) -> float:
    """``d_att`` of raw ``goal`` in ``space`` (components from ``offset``) over the records
    ``outcomes (n, total)`` with ``reached (n, spaces)``; 1 where no record reaches it."""
    if metric.dim >= _IN_ORDER:
        return attained_reference(outcomes, reached, space, offset, goal, metric)
    return _attained(outcomes, reached, space, offset, goal, metric.width, metric.root)


def attained_reference(
    outcomes: np.ndarray,
    reached: np.ndarray,
    space: int,
    offset: int,
    goal: np.ndarray,
    metric: Metric,
) -> float:
    """The numpy definition ``attained_distance`` computes."""
    rows = reached[:, space]
    if not rows.any():
        return 1.0
    return float(np.min(metric.dn(outcomes[rows, offset : offset + metric.dim], goal)))


@njit(cache=True)
def _attained(
    outcomes: np.ndarray,
    reached: np.ndarray,
    space: int,
    offset: int,
    goal: np.ndarray,
    width: np.ndarray,
    root: float,
) -> float:
    dim = goal.shape[0]
    best = 1.0
    found = False
    for k in range(outcomes.shape[0]):
        if not reached[k, space]:
            continue
        squared = 0.0
        for c in range(dim):
            diff = (outcomes[k, offset + c] - goal[c]) / width[c]
            squared += diff * diff
        d = math.sqrt(squared) / root
        if d != d:  # np.min propagates NaN
            return d
        if not found or d < best:
            best = d
            found = True
    return best


def warm() -> None:
    """Compile (or load from numba's cache) the kernel, as a learner calls it."""
    from worker.world.spaces import SPACES, TOTAL_DIM

    outcomes = np.zeros((2, TOTAL_DIM))
    reached = np.ones((2, len(SPACES)), dtype=np.bool_)
    metric = Metric(SPACES[0])
    attained_distance(outcomes, reached, 0, 0, np.zeros(SPACES[0].dim), metric)
