"""The policy size per task (docs/model.md, "Policy size per task"), counted exactly.

For every goal, the entry the learner would choose is the one of least
``perf = dn(outcome, goal) * gamma ** size`` (docs/model.md, "Distance and performance").
Brute force costs goals x entries (10^6 x 10^5 in Omega0); instead one k-d tree holds every
entry of the space and a compiled branch-and-bound search per goal finds the least
``dist * gamma ** size`` (``worker.evaluation.weighted_search``, which says why its answers are
exact). Several values of
gamma can be read in the same traversal (``best_sizes_readings``, ``analyse_readings``): a second
reading costs a fraction of the first.

Ties (equal perf between sizes, e.g. the same outcome reached by a policy and its extension with
``gamma == 1``) go to the smallest size.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from itertools import pairwise
from typing import Any

import numpy as np

from worker.evaluation.weighted_search import LEAF_SIZE, build_tree, least_weighted
from worker.numerics.elementary import integer_powers
from worker.world.spaces import SPACES, OutcomeSpace

_CELLS = 16  # cells per dimension of the spatial order of the goals
_THREADED = 20_000  # fewer goals than this run in one thread: spawning costs more than it saves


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
    """A permutation putting points of the same coarse grid cell next to each other.

    Cell numbers fit 16 bits up to 4 dimensions, where numpy's stable sort is a radix sort
    (a fifth of the cost of sorting 64-bit keys); wider spaces use 64-bit keys.
    """
    dtype = np.uint16 if _CELLS ** points01.shape[1] <= 1 << 16 else np.int64
    cells = np.clip(points01 * _CELLS, 0, _CELLS - 1).astype(dtype)
    key: np.ndarray = np.zeros(len(points01), dtype=dtype)
    scale: Any = dtype(_CELLS)
    for column in cells.T:
        key = key * scale + column
    permutation: np.ndarray = np.argsort(key, kind="stable")
    return permutation


def _weights(gammas: Sequence[float], sizes: np.ndarray) -> np.ndarray:
    """``gamma ** size`` per gamma and entry ``(len(gammas), m)``, as the memories compute it
    (repeated multiplication: libm's ``pow`` differs by CPU)."""
    top = int(sizes.max()) if len(sizes) else 0
    weights = np.empty((len(gammas), len(sizes)))
    for w, gamma in enumerate(gammas):
        if not gamma > 0:
            raise ValueError(f"gamma must be > 0, got {gamma}")
        powers = integer_powers(float(gamma), top + 1)
        if not np.isfinite(powers[-1]):
            raise ValueError(f"gamma ** {top} overflows (gamma {gamma})")
        weights[w] = powers[sizes]
    return weights


def best_sizes_readings(
    outcomes_raw: np.ndarray,
    sizes: np.ndarray,
    space: OutcomeSpace,
    gammas: Sequence[float],
    goals_raw: np.ndarray,
    *,
    workers: int = -1,
) -> np.ndarray:
    """``best_sizes`` for each of ``gammas`` in one traversal: ``(len(gammas), G)``."""
    weights = _weights(gammas, np.zeros(0, dtype=np.int64))  # validates gammas
    outcomes, sizes = _check_memory(outcomes_raw, sizes, space.dim)
    goals = np.asarray(goals_raw, dtype=float)
    if goals.ndim != 2 or goals.shape[1] != space.dim:
        raise ValueError(f"goals_raw must have shape (G, {space.dim}), got {goals.shape}")
    chosen = np.zeros((len(gammas), len(goals)), dtype=np.int64)
    if len(outcomes) == 0 or len(goals) == 0 or len(gammas) == 0:
        return chosen
    # Normalized units; the common 1/sqrt(dim) of dn does not change the argmin and is dropped.
    x = space.normalize(outcomes)
    weights = _weights(gammas, sizes)
    order, start, end, children, lo, hi, least = build_tree(x, weights, LEAF_SIZE)
    tree: Tree = (
        np.ascontiguousarray(x[order]),
        np.ascontiguousarray(weights[:, order]),
        sizes[order],
        start,
        end,
        children,
        lo,
        hi,
        least,
    )
    g01 = space.normalize(goals)
    permutation = _spatial_order(g01)  # consecutive goals walk the same part of the tree
    g = np.ascontiguousarray(g01[permutation])
    found = np.empty((len(gammas), len(g)), dtype=np.int64)
    threads = 1 if len(g) < _THREADED else (os.cpu_count() or 1) if workers == -1 else workers
    if threads == 1:
        least_weighted(*tree, g, found)
    else:
        cuts = np.linspace(0, len(g), threads + 1).astype(np.int64)
        parts = [(g[a:b], found[:, a:b]) for a, b in pairwise(cuts)]
        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(lambda part: _search_into(tree, *part), parts))
    chosen[:, permutation] = found
    return chosen


Tree = tuple[
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
]  # the arguments of ``least_weighted`` before the goals: points, weights, sizes, the nodes


def _search_into(tree: Tree, goals: np.ndarray, out: np.ndarray) -> None:
    """One thread's share of the goals, into its columns of the answer (a view)."""
    part = np.empty(out.shape, dtype=np.int64)
    least_weighted(*tree, np.ascontiguousarray(goals), part)
    out[:] = part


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
    chosen: np.ndarray = best_sizes_readings(
        outcomes_raw, sizes, space, (gamma,), goals_raw, workers=workers
    )[0]
    return chosen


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
    return analyse_readings(
        memory_arrays_by_space,
        spaces,
        (gamma,),
        n_goals,
        rng,
        space_indices,
        max_size=max_size,
        workers=workers,
    )[0]


def analyse_readings(
    memory_arrays_by_space: Mapping[int, tuple[np.ndarray, np.ndarray]],
    spaces: Sequence[OutcomeSpace] = SPACES,
    gammas: Sequence[float] = (1.2,),
    n_goals: int = 1_000_000,
    rng: np.random.Generator | None = None,
    space_indices: Sequence[int] = (0, 1, 2),
    *,
    max_size: int | None = None,
    workers: int = -1,
) -> list[dict[str, Any]]:
    """``analyse`` under each of ``gammas`` on the same goals, in one search per space.

    Entry ``w`` equals ``analyse(..., gamma=gammas[w], rng=...)`` given a generator in the same
    state (the goals are drawn once and shared), at little more than the cost of one reading.
    """
    if rng is None:
        raise ValueError("rng must be a numpy Generator (no global random state)")
    if workers == 0 or workers < -1:
        raise ValueError(f"workers must be -1 (all cores) or at least 1, got {workers}")
    if n_goals < 0:
        raise ValueError(f"n_goals must be >= 0, got {n_goals}")
    _weights(gammas, np.zeros(0, dtype=np.int64))  # bad gammas fail before any goal is drawn
    memory = {}
    for index in space_indices:
        space = spaces[index]
        empty = (np.empty((0, space.dim)), np.empty(0, dtype=np.int64))
        memory[index] = _check_memory(*memory_arrays_by_space.get(index, empty), space.dim)
    longest = max((int(s.max()) for _, s in memory.values() if len(s)), default=0)
    top = max(int(max_size or 0), longest)
    results: list[dict[str, Any]] = [
        {"gamma": float(gamma), "goals": int(n_goals), "spaces": {}} for gamma in gammas
    ]
    for index in space_indices:
        space = spaces[index]
        goals = rng.uniform(space.lo_array, space.hi_array, size=(n_goals, space.dim))
        outcomes, sizes = memory[index]
        chosen = best_sizes_readings(outcomes, sizes, space, gammas, goals, workers=workers)
        for result, row in zip(results, chosen, strict=True):
            counts = np.bincount(row, minlength=top + 1)
            result["spaces"][space.name] = {
                "sizes": list(range(1, top + 1)),
                "counts": [int(c) for c in counts[1:]],
            }
    return results
