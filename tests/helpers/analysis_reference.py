"""The policy-size analysis as it was computed before the compiled search (one scipy k-d tree
per size, bounded queries in chunks): the tests' oracle that the answers did not change.

Kept verbatim (the former ``worker.evaluation.analysis.best_sizes``), for the tests only.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from worker.evaluation.analysis import _check_memory
from worker.numerics.elementary import integer_powers
from worker.world.spaces import OutcomeSpace

_CHUNKS = 16  # goal chunks per bounded query: more chunks, tighter bounds, more calls
_MARGIN = 1.0 + 1e-9  # bound inflation, so rounding never prunes a true improvement
_CELLS = 16  # cells per dimension of the spatial order of the goals
_THREADED = 20_000  # fewer queries than this run in one thread: spawning costs more than it saves


def _spatial_order(points01: np.ndarray) -> np.ndarray:
    """A permutation putting points of the same coarse grid cell next to each other."""
    cells = np.clip((points01 * _CELLS).astype(np.int64), 0, _CELLS - 1)
    key = np.zeros(len(points01), dtype=np.int64)
    for column in cells.T:
        key = key * _CELLS + column
    return np.argsort(key, kind="stable")


def _power(gamma: float, size: int) -> float:
    """``gamma ** size`` as the memories compute it (libm's ``pow`` differs by CPU)."""
    return float(integer_powers(gamma, size + 1)[size])


def _bounded_query(tree: cKDTree, goals: np.ndarray, bound: np.ndarray, workers: int) -> np.ndarray:
    """Nearest distance from each goal to ``tree``, or ``inf`` where none is within its bound.

    Goals are cut into chunks of similar bound (quantiles); a stable radix sort on the chunk
    number keeps the goals' spatial order within each chunk.
    """
    dist = np.full(len(goals), np.inf)
    if len(goals) == 0:
        return dist
    edges = np.quantile(bound, np.linspace(0.0, 1.0, _CHUNKS + 1)[1:-1])
    key = np.searchsorted(edges, bound).astype(np.uint8)
    order = np.argsort(key, kind="stable")
    for chunk in np.split(order, np.cumsum(np.bincount(key, minlength=_CHUNKS))[:-1]):
        ub = float(bound[chunk].max()) * _MARGIN if len(chunk) else 0.0
        if ub == 0.0:
            continue  # exact hits already: nothing can be strictly better
        threads = workers if len(chunk) >= _THREADED else 1
        dist[chunk], _ = tree.query(goals[chunk], k=1, distance_upper_bound=ub, workers=threads)
    return dist


def best_sizes(
    outcomes_raw: np.ndarray,
    sizes: np.ndarray,
    space: OutcomeSpace,
    gamma: float,
    goals_raw: np.ndarray,
    *,
    workers: int = -1,
) -> np.ndarray:
    """The size of the least-perf entry for each goal ``(G,)``; 0 where the memory is empty."""
    if not gamma > 0:
        raise ValueError(f"gamma must be > 0, got {gamma}")
    outcomes, sizes = _check_memory(outcomes_raw, sizes, space.dim)
    goals = np.asarray(goals_raw, dtype=float)
    if goals.ndim != 2 or goals.shape[1] != space.dim:
        raise ValueError(f"goals_raw must have shape (G, {space.dim}), got {goals.shape}")
    if len(outcomes) == 0 or len(goals) == 0:
        return np.zeros(len(goals), dtype=np.int64)
    # Normalized units; the common 1/sqrt(dim) of dn does not change the argmin and is dropped.
    x = space.normalize(outcomes)
    g01 = space.normalize(goals)
    permutation = _spatial_order(g01)
    g = g01[permutation]
    levels = np.unique(sizes)

    threads = workers if len(g) >= _THREADED else 1
    dist, _ = cKDTree(x[sizes == levels[0]]).query(g, k=1, workers=threads)
    best = dist * _power(gamma, int(levels[0]))  # best perf * sqrt(dim), per goal
    chosen = np.full(len(g), levels[0], dtype=np.int64)
    lower = np.zeros(len(g))  # a lower bound on the distance to any entry not yet visited
    active = np.arange(len(g))
    retire = gamma >= 1  # a goal beaten at size s stays beaten at longer sizes only then
    for j, size in enumerate(levels[1:], start=1):
        factor = _power(gamma, int(size))
        if retire:
            # Free: no entry of size >= ``size`` is nearer than ``lower``.
            active = active[lower[active] * factor <= best[active] * _MARGIN]
            if j == 1 and len(levels) > 2:  # once: its distances keep retiring goals later
                union = cKDTree(x[sizes >= size])
                lower[active] = _bounded_query(union, g[active], best[active] / factor, workers)
                active = active[np.isfinite(lower[active])]
        if len(active) == 0:
            break
        dist = _bounded_query(cKDTree(x[sizes == size]), g[active], best[active] / factor, workers)
        perf = dist * factor
        better = perf < best[active]
        best[active[better]] = perf[better]
        chosen[active[better]] = size
    result = np.empty_like(chosen)
    result[permutation] = chosen
    return result
