"""The least weighted distance per goal, answered a group of goals at a time, compiled.

Why this module: the policy-size analysis asks, for each of 10^6 uniform goals per space, the
size of the entry of least ``dist(entry, goal) * weight(entry)`` (``weighted_search`` builds the
k-d tree every entry is in). A branch-and-bound search per goal repeats nearly the same descent
for neighbouring goals. Here the goals are sorted into the cells of a grid (a counting sort);
for each cell one descent of the tree, bounded by the box of the cell's goals, collects the
entries that can win anywhere in that box; a cell with many goals and many candidates is split
at its goals' median (a group's candidates are its parent's less those its smaller box rules
out) until each group's goals compare their few candidates one by one. A group whose candidates
all have one size answers that size without comparing anything (far from the memory, or inside
a region one size owns).

Exact, bit for bit the answers of a search per goal, and of the former scipy trees per size:

- a goal's ``perf`` is computed from a candidate as a point's always was: the squared
  differences summed in dimension order (scipy's order below 8 dimensions), ``sqrt``, times the
  weight; ties go to the smallest size, so the answer is the least ``(perf, size)`` over any
  set that holds every entry of least perf, whatever the set's order or the tree's shape;
- an entry is left out only if a lower bound of its perf over a group's box exceeds an upper
  bound of another entry's perf over that box. Both are computed from the box's faces with the
  same operations as a goal's perf, in the same order; rounding is monotone (a difference in
  each operand, a square in the magnitude, a sum, ``sqrt`` and a product), so for every goal in
  the box the lower bound never exceeds its computed perf and the upper bound is never below it:
  an entry left out is strictly worse than another for every goal of the group, and no margin
  is needed;
- a box is the tight box of its goals (their own coordinates), so no goal lies outside it by
  rounding.

No fast-math, no parallel loop inside a kernel, only IEEE subtractions, multiplications,
comparisons, additions and square roots: the answers do not depend on the CPU
(docs/determinism.md). Cells are independent, so threads may split them (``nogil``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from worker.evaluation.weighted_search import STACK

GOALS_PER_CELL = 64  # goals a cell of the grid holds, on average (uniform goals)
# A group of more goals than _GROUP with more candidates than _FEW is split: below, comparing
# costs less than splitting (measured on IM-PB's memories, bench.bench_analysis).
_GROUP = 32
_FEW = 32
_DEPTH = 40  # splits of a cell at most (median splits: log2 of its goals)


def cells_per_side(goals: int, dim: int) -> int:
    """The grid's cells per dimension: about ``GOALS_PER_CELL`` uniform goals a cell."""
    return max(1, round((max(goals, 1) / GOALS_PER_CELL) ** (1.0 / max(dim, 1))))


@njit(cache=True, nogil=True)
def sort_into_cells(goals01: np.ndarray, cells: int) -> tuple[np.ndarray, np.ndarray]:
    """The goals' permutation by grid cell (a stable counting sort) and each cell's offsets.

    Goals of cell ``c`` are ``order[offsets[c]:offsets[c + 1]]``; a goal outside [0, 1] falls
    in the border cell (the grid only groups goals: any grouping gives the same answers).
    """
    n, d = goals01.shape
    total = cells**d
    cell = np.empty(n, dtype=np.int64)
    counts = np.zeros(total + 1, dtype=np.int64)
    for q in range(n):
        key = 0
        for j in range(d):
            v = goals01[q, j] * cells
            key = key * cells + (cells - 1 if v >= cells - 1 else int(v) if v > 0.0 else 0)
        cell[q] = key
        counts[key + 1] += 1
    offsets = np.cumsum(counts)
    fill = offsets[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for q in range(n):
        order[fill[cell[q]]] = q
        fill[cell[q]] += 1
    return order, offsets


@njit(cache=True, nogil=True)
def least_weighted_cells(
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
    order: np.ndarray,
    offsets: np.ndarray,
    first_cell: int,
    last_cell: int,
    chosen: np.ndarray,
) -> None:
    """``chosen[w, q]`` = the size of the entry of least ``dist * weights[w]`` for every goal
    ``q`` of cells ``first_cell .. last_cell - 1``, ties to the smallest size.

    The tree's arrays are ``weighted_search.build_tree``'s nodes, with the points, weights and
    sizes in the tree's order; ``order`` and ``offsets`` are ``sort_into_cells``' (``order`` is
    permuted within each cell as its goals are split).
    """
    n_w, n = weights.shape
    d = points.shape[1]
    glo = np.empty(d)
    ghi = np.empty(d)
    upper = np.empty(n_w)
    single = np.empty(n_w, dtype=np.int64)
    found = np.empty(n, dtype=np.int64)  # a cell's candidates (the descent's)
    pool = np.empty(max(16, n // 8), dtype=np.int64)  # its groups' candidates, depth by depth
    base = np.zeros(_DEPTH, dtype=np.int64)  # where depth t's list starts in ``pool``
    counts = np.zeros(_DEPTH, dtype=np.int64)
    low = np.empty(n)
    stack = np.empty(STACK, dtype=np.int64)
    bounds = np.empty(STACK)
    groups = np.empty((_DEPTH + 1, 3), dtype=np.int64)  # (first, end, depth) of goal groups
    for c in range(first_cell, last_cell):
        a, b = offsets[c], offsets[c + 1]
        if a == b:
            continue
        _goal_box(goals, order, a, b, glo, ghi)
        counts[0] = _descend(
            points,
            weights,
            tree_start,
            tree_end,
            children,
            lo,
            hi,
            least,
            glo,
            ghi,
            upper,
            stack,
            bounds,
            found,
        )
        groups[0, 0], groups[0, 1], groups[0, 2] = a, b, 1
        top = 1
        while top > 0:
            top -= 1
            ga, gb, depth = groups[top, 0], groups[top, 1], groups[top, 2]
            start = 0 if depth == 1 else base[depth - 1] + counts[depth - 1]
            if start + counts[depth - 1] > len(pool):
                grown = np.empty(2 * (start + counts[depth - 1]), dtype=np.int64)
                grown[: len(pool)] = pool
                pool = grown
            base[depth] = start
            parent = found if depth == 1 else pool[base[depth - 1] :]
            mine = pool[start:]
            if depth > 1:
                _goal_box(goals, order, ga, gb, glo, ghi)
            # A goal group's candidates: its parent's, less those its own box rules out.
            for w in range(n_w):
                upper[w] = np.inf
            for r in range(counts[depth - 1]):
                i = parent[r]
                lower, higher = _point_box(points, i, glo, ghi)
                low[r] = lower
                for w in range(n_w):
                    if higher * weights[w, i] < upper[w]:
                        upper[w] = higher * weights[w, i]
            for w in range(n_w):
                single[w] = 0
            kept = 0
            for r in range(counts[depth - 1]):
                i = parent[r]
                keep = False
                for w in range(n_w):
                    if not low[r] * weights[w, i] > upper[w]:
                        keep = True
                        if single[w] == 0:
                            single[w] = sizes[i]
                        elif single[w] != sizes[i]:
                            single[w] = -1
                if keep:
                    mine[kept] = i
                    kept += 1
            counts[depth] = kept
            # Under weighting ``w``, candidates of one size answer that size for every goal of
            # the group (an entry of another size is worse everywhere in it).
            mixed = False
            for w in range(n_w):
                if single[w] < 0:
                    mixed = True
                else:
                    for r in range(ga, gb):
                        chosen[w, order[r]] = single[w]
            if not mixed:
                continue
            if gb - ga > _GROUP and kept > _FEW and depth + 1 < _DEPTH:
                middle = _split(goals, order, ga, gb, glo, ghi)
                groups[top, 0], groups[top, 1], groups[top, 2] = ga, middle, depth + 1
                groups[top + 1, 0], groups[top + 1, 1], groups[top + 1, 2] = middle, gb, depth + 1
                top += 2
                continue
            _compare(points, weights, sizes, mine, kept, goals, order, ga, gb, single, chosen)


@njit(cache=True, nogil=True)
def _goal_box(
    goals: np.ndarray, order: np.ndarray, a: int, b: int, glo: np.ndarray, ghi: np.ndarray
) -> None:
    """The tight box of goals ``order[a:b]``, into ``glo``, ``ghi``."""
    for j in range(goals.shape[1]):
        glo[j] = goals[order[a], j]
        ghi[j] = goals[order[a], j]
    for r in range(a + 1, b):
        for j in range(goals.shape[1]):
            v = goals[order[r], j]
            if v < glo[j]:
                glo[j] = v
            if v > ghi[j]:
                ghi[j] = v


@njit(cache=True, nogil=True)
def _point_box(points: np.ndarray, i: int, glo: np.ndarray, ghi: np.ndarray) -> tuple[float, float]:
    """The least and the largest distance from entry ``i`` to the goals' box, each summed as a
    goal's distance is (the least never above, the largest never below, any goal's in it)."""
    low = 0.0
    high = 0.0
    for j in range(glo.shape[0]):
        p = points[i, j]
        if p < glo[j]:
            t = p - glo[j]
            low += t * t
        elif p > ghi[j]:
            t = p - ghi[j]
            low += t * t
        t = p - glo[j]
        u = p - ghi[j]
        high += t * t if t * t > u * u else u * u
    return np.sqrt(low), np.sqrt(high)


@njit(cache=True, nogil=True)
def _descend(
    points: np.ndarray,
    weights: np.ndarray,
    tree_start: np.ndarray,
    tree_end: np.ndarray,
    children: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    least: np.ndarray,
    glo: np.ndarray,
    ghi: np.ndarray,
    upper: np.ndarray,
    stack: np.ndarray,
    bounds: np.ndarray,
    found: np.ndarray,
) -> int:
    """The entries that may win somewhere in the goals' box, into ``found``; how many.

    ``upper[w]`` is kept the least, over entries seen, of an entry's largest perf in the box;
    a node whose least perf in the box is above it under every weighting is skipped. Entries
    met before ``upper`` settled may still be ruled out by the caller's pass.
    """
    n_w = weights.shape[0]
    for w in range(n_w):
        upper[w] = np.inf
    m = 0
    stack[0] = 0
    bounds[0] = _box_box(lo, hi, 0, glo, ghi)
    top = 1
    while top > 0:
        top -= 1
        k = stack[top]
        useful = False
        for w in range(n_w):
            if not bounds[top] * least[w, k] > upper[w]:
                useful = True
        if not useful:
            continue
        if children[k, 0] < 0:
            for i in range(tree_start[k], tree_end[k]):
                low, high = _point_box(points, i, glo, ghi)
                keep = False
                for w in range(n_w):
                    if high * weights[w, i] < upper[w]:
                        upper[w] = high * weights[w, i]
                    if not low * weights[w, i] > upper[w]:
                        keep = True
                if keep:
                    found[m] = i
                    m += 1
            continue
        near, far = children[k, 0], children[k, 1]
        near_bound = _box_box(lo, hi, near, glo, ghi)
        far_bound = _box_box(lo, hi, far, glo, ghi)
        if far_bound < near_bound:
            near, far = far, near
            near_bound, far_bound = far_bound, near_bound
        stack[top], bounds[top] = far, far_bound
        stack[top + 1], bounds[top + 1] = near, near_bound
        top += 2
    return m


@njit(cache=True, nogil=True)
def _split(
    goals: np.ndarray, order: np.ndarray, a: int, b: int, glo: np.ndarray, ghi: np.ndarray
) -> int:
    """Goals ``order[a:b]`` reordered by their widest side of the box; the middle index."""
    axis = 0
    for j in range(1, glo.shape[0]):
        if ghi[j] - glo[j] > ghi[axis] - glo[axis]:
            axis = j
    segment = order[a:b].copy()
    order[a:b] = segment[np.argsort(goals[segment, axis], kind="mergesort")]
    middle: int = (a + b) // 2
    return middle


@njit(cache=True, nogil=True)
def _compare(
    points: np.ndarray,
    weights: np.ndarray,
    sizes: np.ndarray,
    candidates: np.ndarray,
    kept: int,
    goals: np.ndarray,
    order: np.ndarray,
    a: int,
    b: int,
    single: np.ndarray,
    chosen: np.ndarray,
) -> None:
    """Each goal ``order[a:b]`` against every candidate, as a search per goal computes perf,
    for the weightings whose candidates have more than one size (``single[w] < 0``)."""
    n_w = weights.shape[0]
    best = np.empty(n_w)
    pick = np.empty(n_w, dtype=np.int64)
    for r in range(a, b):
        q = order[r]
        for w in range(n_w):
            best[w] = np.inf
            pick[w] = 0
        for e in range(kept):
            i = candidates[e]
            s = 0.0
            for j in range(goals.shape[1]):
                t = points[i, j] - goals[q, j]
                s += t * t
            dist = np.sqrt(s)
            for w in range(n_w):
                perf = dist * weights[w, i]
                if perf < best[w] or (perf == best[w] and sizes[i] < pick[w]):
                    best[w] = perf
                    pick[w] = sizes[i]
        for w in range(n_w):
            if single[w] < 0:
                chosen[w, q] = pick[w]


@njit(cache=True, nogil=True)
def _box_box(lo: np.ndarray, hi: np.ndarray, k: int, glo: np.ndarray, ghi: np.ndarray) -> float:
    """Least distance between node ``k``'s box and the goals' box, summed as a point's
    distance is (never above any point-to-goal distance between them)."""
    s = 0.0
    for j in range(glo.shape[0]):
        if hi[k, j] < glo[j]:
            t = hi[k, j] - glo[j]
            s += t * t
        elif lo[k, j] > ghi[j]:
            t = lo[k, j] - ghi[j]
            s += t * t
    distance: float = np.sqrt(s)
    return distance


def warm() -> None:
    """Compile (or load from numba's cache) the cell sort and search, e.g. at install time."""
    from worker.evaluation.weighted_search import LEAF_SIZE, build_tree

    points = np.linspace(0.0, 1.0, 60).reshape(20, 3)
    weights = np.ones((1, 20))
    order, start, end, children, lo, hi, least = build_tree(points, weights, LEAF_SIZE)
    sizes = np.ones(20, dtype=np.int64)
    tree = (points[order], weights[:, order], sizes, start, end, children, lo, hi, least)
    goals = points[:4].copy()
    by_cell, offsets = sort_into_cells(goals, 2)
    chosen = np.empty((1, 4), dtype=np.int64)
    least_weighted_cells(*tree, goals, by_cell, offsets, 0, len(offsets) - 1, chosen)
