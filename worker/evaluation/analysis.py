"""The policy size per task (docs/model.md, "Policy size per task"), counted exactly.

For every goal, the entry the learner would choose is the one of least
``perf = dn(outcome, goal) * gamma ** size`` (docs/model.md, "Distance and performance").
Brute force costs goals x entries (10^6 x 10^5 in Omega0); instead one k-d tree holds every
distinct outcome of the space (``worker.evaluation.weighted_search``), the goals are grouped
into the cells of a grid, and for each cell one compiled descent of the tree finds the few
entries that can win in it, which the cell's goals alone then compare
(``worker.evaluation.cell_search``, which says why its answers are exact). Several values of
gamma are read in the same traversal (``best_sizes_readings``, ``analyse_readings``): a second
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

from worker.evaluation.cell_search import cells_per_side, least_weighted_cells, sort_into_cells
from worker.evaluation.weighted_search import LEAF_SIZE, build_tree
from worker.numerics.elementary import integer_powers
from worker.world.spaces import SPACES, OutcomeSpace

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


def _shortest_of_each_outcome(x: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One entry per distinct outcome, of its smallest size (outcomes in a stable order).

    A memory repeats outcomes (a policy and its extensions that leave an object where it was:
    a fifth of Omega2's entries are distinct in an IM-PB run). Entries at the same point have
    the same distance to any goal; with every ``gamma >= 1`` the smallest size has the least
    weight under every reading, so its perf is never above the others' and a tie goes to it:
    the others can never be chosen, and leaving them out changes no answer.
    """
    if len(x) < 2:
        return x, sizes
    by_point = np.lexsort((sizes, *x.T[::-1]))  # by coordinates, then size: the first is least
    xs = x[by_point]
    first = np.ones(len(xs), dtype=bool)
    first[1:] = (xs[1:] != xs[:-1]).any(axis=1)
    keep = np.sort(by_point[first])  # the memory's own order, as if the others were absent
    return np.ascontiguousarray(x[keep]), sizes[keep]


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
    if min(gammas) >= 1:
        x, sizes = _shortest_of_each_outcome(x, sizes)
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
    g01 = np.ascontiguousarray(space.normalize(goals))
    # Goals grouped by grid cell: one descent of the tree per cell finds the entries that can
    # win in it, which the cell's goals alone then compare (``cell_search``).
    by_cell, offsets = sort_into_cells(g01, cells_per_side(len(g01), space.dim))
    cells = len(offsets) - 1
    threads = 1 if len(g01) < _THREADED else (os.cpu_count() or 1) if workers == -1 else workers
    if threads == 1:
        least_weighted_cells(*tree, g01, by_cell, offsets, 0, cells, chosen)
    else:
        # Each thread its own cells, hence its own goals' columns: no two write the same one.
        cuts = np.linspace(0, cells, threads + 1).astype(np.int64)
        with ThreadPoolExecutor(threads) as pool:
            list(
                pool.map(
                    lambda cut: least_weighted_cells(
                        *tree, g01, by_cell, offsets, int(cut[0]), int(cut[1]), chosen
                    ),
                    pairwise(cuts),
                )
            )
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
]  # the tree's arguments of the searches, before the goals: points, weights, sizes, the nodes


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
