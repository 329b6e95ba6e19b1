"""The policy-size analysis' k-d tree: every entry of a space, and each node's least weight.

Why this module: the policy-size analysis asks, for each of 10^6 goals per space, which entry of
the memory minimises ``dn(outcome, goal) * gamma ** size``: a nearest-neighbour question under a
weight per entry. Rather than a tree per size queried size after size, one k-d tree holds
every entry and each node knows the least weight below it (one row per weighting: the analysis
under several values of gamma shares one tree), so that a search can skip a node when even its
least weight times its box distance cannot beat the best so far
(``worker.evaluation.cell_search``, which says why its answers are exact: the same as scipy's
per-size answers, bit for bit).

The boxes are tight (the nodes' own points' coordinates), so a bound computed from a box's faces
uses the coordinates a point inside could have; the build only compares and sorts, so the tree
does not depend on the CPU (docs/determinism.md).
"""

from __future__ import annotations

import numpy as np
from numba import njit

LEAF_SIZE = 16
STACK = 256  # a descent's stack: the tree's depth + 1 at most (median splits: log2 of the entries)


@njit(cache=True, nogil=True)
def build_tree(
    points: np.ndarray, weights: np.ndarray, leaf_size: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A k-d tree over ``points (n, d)``: split at the median of the widest side of each box.

    Returns ``order`` (the points' permutation: node ``k`` holds ``order[start[k]:end[k]]``),
    ``start``, ``end``, ``children`` (``(nodes, 2)``, -1 for a leaf), the tight boxes ``lo``,
    ``hi`` (``(nodes, d)``) and ``least`` (``(weightings, nodes)``, the least weight in the
    node). ``weights`` is ``(weightings, n)``.
    """
    n, d = points.shape
    order = np.arange(n)
    capacity = max(1, 2 * (n // max(1, leaf_size // 2) + 1))
    start = np.empty(capacity, dtype=np.int64)
    end = np.empty(capacity, dtype=np.int64)
    children = np.full((capacity, 2), -1, dtype=np.int64)
    lo = np.empty((capacity, d))
    hi = np.empty((capacity, d))
    least = np.empty((weights.shape[0], capacity))
    count = 1
    start[0], end[0] = 0, n
    stack = np.empty(capacity, dtype=np.int64)
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        k = stack[top]
        a, b = start[k], end[k]
        for j in range(d):
            lo[k, j] = points[order[a], j]
            hi[k, j] = points[order[a], j]
        for w in range(weights.shape[0]):
            least[w, k] = weights[w, order[a]]
        for i in range(a + 1, b):
            p = order[i]
            for j in range(d):
                v = points[p, j]
                if v < lo[k, j]:
                    lo[k, j] = v
                if v > hi[k, j]:
                    hi[k, j] = v
            for w in range(weights.shape[0]):
                if weights[w, p] < least[w, k]:
                    least[w, k] = weights[w, p]
        if b - a <= leaf_size:
            continue
        axis = 0
        for j in range(1, d):
            if hi[k, j] - lo[k, j] > hi[k, axis] - lo[k, axis]:
                axis = j
        if hi[k, axis] == lo[k, axis]:
            continue  # all points equal: a leaf, however many
        segment = order[a:b]
        order[a:b] = segment[np.argsort(points[segment, axis], kind="mergesort")]
        middle = (a + b) // 2
        start[count], end[count] = a, middle
        start[count + 1], end[count + 1] = middle, b
        children[k, 0], children[k, 1] = count, count + 1
        stack[top], stack[top + 1] = count, count + 1
        top += 2
        count += 2
    return (
        order,
        start[:count].copy(),
        end[:count].copy(),
        children[:count].copy(),
        lo[:count].copy(),
        hi[:count].copy(),
        least[:, :count].copy(),
    )


def warm() -> None:
    """Compile (or load from numba's cache) the tree's build, e.g. at install time, so that the
    first analysis of a machine does not wait for the compiler."""
    points = np.linspace(0.0, 1.0, 60).reshape(20, 3)
    build_tree(points, np.ones((1, 20)), LEAF_SIZE)
