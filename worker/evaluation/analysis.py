"""The policy size per task (docs/model.md, "Policy size per task"), counted exactly.

For every goal, the entry the learner would choose is the one of least
``perf = dn(outcome, goal) * gamma ** size`` (docs/model.md, "Distance and performance"). Brute
force costs goals x entries
(10^6 x 10^5 in Omega0); instead there is one k-d tree per size over the normalized outcomes of
that size, so the best entry *of a size* is one nearest-neighbour query and the best entry is the
best of the per-size winners. Two exact prunings keep this near the cost of ~3 full queries rather
than one per size:

- sizes are visited in increasing order and each query is bounded by the best perf so far
  (``distance_upper_bound = best / gamma ** size``);
- before the second size ``s``, one bounded query on a tree of all entries of size ``>= s`` retires
  the goals with no such entry within ``best / gamma ** s``: no longer size can beat them. The
  distances it returns are lower bounds for every longer size, so at each later size ``s'`` the
  goals with ``lower * gamma ** s' > best`` retire without a query (valid for ``gamma >= 1``;
  with ``gamma < 1`` longer sizes weigh less and no goal is retired).

cKDTree takes a single scalar ``distance_upper_bound``, so goals are sorted by their bound and
queried in chunks, each with its chunk's largest bound; goals are first put in a coarse spatial
order so that consecutive queries walk the same part of the tree.

Ties (equal perf between sizes, e.g. the same outcome reached by a policy and its extension with
``gamma == 1``) go to the smallest size: a later size must be strictly better to replace it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from worker.numerics.elementary import integer_powers
from worker.world.spaces import SPACES, OutcomeSpace

_CHUNKS = 16  # goal chunks per bounded query: more chunks, tighter bounds, more calls
_MARGIN = 1.0 + 1e-9  # bound inflation, so rounding never prunes a true improvement
_CELLS = 16  # cells per dimension of the spatial order of the goals
_THREADED = 20_000  # fewer queries than this run in one thread: spawning costs more than it saves


def _check_memory(
    outcomes_raw: np.ndarray, sizes: np.ndarray, dim: int
) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(outcomes (m, dim) float, sizes (m,) int64)``; an empty memory is allowed."""
    outcomes = np.asarray(outcomes_raw, dtype=float)
    if outcomes.size == 0:
        outcomes = outcomes.reshape(0, dim)
    sizes = np.asarray(sizes)
    if outcomes.ndim != 2 or outcomes.shape[1] != dim:
        raise ValueError(f"outcomes_raw must have shape (m, {dim}), got {outcomes.shape}")
    if sizes.shape != (len(outcomes),):
        raise ValueError(f"sizes must have shape ({len(outcomes)},), got {sizes.shape}")
    if len(sizes) and (not np.issubdtype(sizes.dtype, np.integer) or sizes.min() < 1):
        raise ValueError("sizes must be integers >= 1")
    if not np.isfinite(outcomes).all():
        raise ValueError("outcomes_raw must be finite")
    return outcomes, sizes.astype(np.int64)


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
    best = np.asarray(dist) * _power(
        gamma, int(levels[0])
    )  # dist is an array: g holds rows  # best perf * sqrt(dim), per goal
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


def policy_size_counts(
    outcomes_raw: np.ndarray,
    sizes: np.ndarray,
    space: OutcomeSpace,
    gamma: float,
    goals_raw: np.ndarray,
    *,
    max_size: int | None = None,
    workers: int = -1,
) -> np.ndarray:
    """How many goals choose an entry of each size: ``counts[size]``, ``counts[0]`` unused (0).

    The length is ``max(max_size, sizes.max()) + 1``; an empty memory gives all zeros.
    """
    chosen = best_sizes(outcomes_raw, sizes, space, gamma, goals_raw, workers=workers)
    top = max(int(max_size or 0), int(np.max(sizes)) if np.size(sizes) else 0)
    counts = np.bincount(chosen, minlength=top + 1).astype(np.int64)
    counts[0] = 0
    return counts


def analyse(
    memory_arrays_by_space: Mapping[int, tuple[np.ndarray, np.ndarray]],
    spaces: Sequence[OutcomeSpace] = SPACES,
    gamma: float = 1.2,
    n_goals: int = 1_000_000,
    rng: np.random.Generator | None = None,
    space_indices: Sequence[int] = (0, 1, 2),
    *,
    max_size: int | None = None,
    workers: int = -1,
) -> dict[str, Any]:
    """The policy-size histogram of each analysed space, JSON-ready.

    Goals are drawn uniformly in each space's bounds from ``rng``, in the order of
    ``space_indices``, even for a space without entries, so the goals of one space do not depend
    on which other spaces were reached. All spaces share one size axis ``1..max_size`` (by default
    the longest entry over the analysed spaces).
    """
    if rng is None:
        raise ValueError("rng must be a numpy Generator (no global random state)")
    if workers == 0 or workers < -1:
        raise ValueError(f"workers must be -1 (all cores) or at least 1, got {workers}")
    if n_goals < 0:
        raise ValueError(f"n_goals must be >= 0, got {n_goals}")
    memory = {}
    for index in space_indices:
        space = spaces[index]
        empty = (np.empty((0, space.dim)), np.empty(0, dtype=np.int64))
        memory[index] = _check_memory(*memory_arrays_by_space.get(index, empty), space.dim)
    longest = max((int(s.max()) for _, s in memory.values() if len(s)), default=0)
    top = max(int(max_size or 0), longest)
    result: dict[str, Any] = {"gamma": float(gamma), "goals": int(n_goals), "spaces": {}}
    for index in space_indices:
        space = spaces[index]
        goals = rng.uniform(space.lo_array, space.hi_array, size=(n_goals, space.dim))
        outcomes, sizes = memory[index]
        counts = policy_size_counts(
            outcomes, sizes, space, gamma, goals, max_size=top, workers=workers
        )
        result["spaces"][space.name] = {
            "sizes": list(range(1, top + 1)),
            "counts": [int(c) for c in counts[1:]],
        }
    return result
