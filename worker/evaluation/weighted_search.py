"""The least weighted distance ``dist(entry, goal) * weight(entry)`` per goal, compiled.

Why this module: the policy-size analysis asks, for each of 10^6 goals per space, which entry of
the memory minimises ``dn(outcome, goal) * gamma ** size``: a nearest-neighbour question under a
weight per entry. It was answered with one scipy k-d tree per size and bounded queries in chunks
(about 10 s of CPU per IM-PB run at the paper's scale); here one k-d tree holds every entry, each
node knows the least weight below it, and one depth-first search per goal, nearer child first,
skips a node when even its least weight times its box distance cannot beat the best so far.
Several weightings (the analysis under several values of gamma) share one traversal: a node is
skipped only when it cannot improve any of them.

Exact, not approximate, and the same answers as before bit for bit:

- a distance is ``sqrt`` of the squared differences summed in dimension order, which is how
  scipy's trees sum them (``sqeuclidean_distance_double``: its 4-way unrolled form adds in
  order below 8 dimensions; the analysed spaces have at most 4), and ``perf = dist * weight``;
  the least ``dist`` of a size times that size's weight is the least ``perf`` of the size
  (IEEE rounding is monotone), so the winner is the one scipy's per-size answers gave;
- the box bound is computed from the box's own coordinates with the same operations in the
  same order; each of its terms is at most the corresponding term of any point inside (monotone
  rounding of a difference and a square), so the bound never exceeds a point's ``perf``: a
  skipped node never held a better or an equal entry, and no safety margin is needed;
- ties (equal ``perf``) go to the smallest size, whatever order entries are visited in, so the
  tree's shape cannot change an answer.

No fast-math, no parallel loop inside a kernel, only IEEE additions, multiplications,
comparisons and square roots: the results do not depend on the CPU (docs/determinism.md).
Goals are independent, so threads may split them (``nogil``) without changing any answer.
"""

from __future__ import annotations

import numpy as np
from numba import njit

LEAF_SIZE = 16
STACK = 256  # a search's stack: the tree's depth + 1 at most (median splits: log2 of the entries)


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


@njit(cache=True, nogil=True)
def _box_distance(lo: np.ndarray, hi: np.ndarray, k: int, g: np.ndarray) -> float:
    """Distance from ``g`` to box ``k``, summed as a point's distance is (never above it)."""
    s = 0.0
    for j in range(g.shape[0]):
        if g[j] < lo[k, j]:
            t = lo[k, j] - g[j]
            s += t * t
        elif g[j] > hi[k, j]:
            t = g[j] - hi[k, j]
            s += t * t
    distance: float = np.sqrt(s)
    return distance


@njit(cache=True, nogil=True)
def least_weighted(
    points: np.ndarray,
    weights: np.ndarray,
    sizes: np.ndarray,
    tree_start: np.ndarray,
    tree_end: np.ndarray,
    children: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    least: np.ndarray,
    goals: np.ndarray,
    chosen: np.ndarray,
) -> None:
    """For each goal and weighting ``w``: ``chosen[w, goal]`` = the size of the entry of least
    ``dist * weights[w]``, ties to the smallest size.

    ``points``, ``weights`` and ``sizes`` are in the tree's order (``build_tree``'s ``order``).
    """
    n_w = weights.shape[0]
    d = points.shape[1]
    best = np.empty(n_w)
    pick = np.empty(n_w, dtype=np.int64)
    previous = np.zeros(n_w, dtype=np.int64)  # the last goal's winners: a first upper bound
    stack = np.empty(STACK, dtype=np.int64)
    bounds = np.empty(STACK)  # each stacked node's box distance (a node's bound never changes)
    for q in range(goals.shape[0]):
        g = goals[q]
        for w in range(n_w):
            # Any entry's perf bounds the least from above; the last goal's winner is usually
            # close to this one's (goals come in spatial order), so the search prunes at once.
            i = previous[w]
            s = 0.0
            for j in range(d):
                t = points[i, j] - g[j]
                s += t * t
            best[w] = np.sqrt(s) * weights[w, i]
            pick[w] = sizes[i]
        stack[0] = 0
        bounds[0] = _box_distance(lo, hi, 0, g)
        top = 1
        while top > 0:
            top -= 1
            k = stack[top]
            useful = False
            for w in range(n_w):
                if not bounds[top] * least[w, k] > best[w]:
                    useful = True
            if not useful:
                continue
            if children[k, 0] < 0:
                for i in range(tree_start[k], tree_end[k]):
                    s = 0.0
                    for j in range(d):
                        t = points[i, j] - g[j]
                        s += t * t
                    dist = np.sqrt(s)
                    for w in range(n_w):
                        perf = dist * weights[w, i]
                        if perf < best[w] or (perf == best[w] and sizes[i] < pick[w]):
                            best[w] = perf
                            pick[w] = sizes[i]
                            previous[w] = i
                continue
            near, far = children[k, 0], children[k, 1]
            near_bound = _box_distance(lo, hi, near, g)
            far_bound = _box_distance(lo, hi, far, g)
            if far_bound < near_bound:
                near, far = far, near
                near_bound, far_bound = far_bound, near_bound
            stack[top], bounds[top] = far, far_bound  # the nearer child is visited first
            stack[top + 1], bounds[top + 1] = near, near_bound
            top += 2
        for w in range(n_w):
            chosen[w, q] = pick[w]


def warm() -> None:
    """Compile (or load from numba's cache) the tree's build and search, e.g. at install time,
    so that the first analysis of a machine does not wait for the compiler."""
    points = np.linspace(0.0, 1.0, 60).reshape(20, 3)
    weights = np.ones((1, 20))
    order, start, end, children, lo, hi, least = build_tree(points, weights, LEAF_SIZE)
    chosen = np.empty((1, 2), dtype=np.int64)
    sizes = np.ones(20, dtype=np.int64)
    tree = (points[order], weights[:, order], sizes, start, end, children, lo, hi, least)
    least_weighted(*tree, points[:2].copy(), chosen)
