"""The episodic memory's writes of one iteration, compiled: every space's entries in one call.

Why: ``EpisodicMemory.add`` runs every iteration of every learner, and written with numpy it was
a dozen small calls per space reached (the rows reaching it, their outcomes, sizes and starts,
four buffers extended): ~10-17 us an iteration, more than the arithmetic by far. Here one
compiled call walks the records once and writes each entry's outcome, size, start and origin
straight into the spaces' buffers, which the memory has made room for beforehand
(``append_entries``' arguments are those buffers' whole arrays, bound once per reallocation).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# The rows of ``append_entries``' table of counters, one column per space.
OFFSET, LENGTH, MIN_SIZE, ADDED = 0, 1, 2, 3


@njit(cache=True)
def append_entries(
    outcomes: np.ndarray,
    reached: np.ndarray,
    start: int,
    origin: int,
    points: tuple[np.ndarray, ...],
    sizes: tuple[np.ndarray, ...],
    starts: tuple[np.ndarray, ...],
    origins: tuple[np.ndarray, ...],
    counts: np.ndarray,
) -> int:
    """Append the entries of one executed policy (``n`` records) to every space it reached.

    Space ``i``'s entries are the records ``k`` reaching it, in order: raw outcome
    ``outcomes[k, o:o + dim_i]`` (``o = counts[OFFSET, i]``) to ``points[i]``, size ``k + 1``
    to ``sizes[i]``, the policy's first primitive ``start`` to ``starts[i]`` and ``origin``
    for the last record (-1 for the others) to ``origins[i]``, all from row
    ``counts[LENGTH, i]`` on (the buffers have room for ``n`` more rows each). Advances
    ``counts[LENGTH]``, lowers ``counts[MIN_SIZE]`` (the least size of a space's entries, 0
    while it has none) and writes how many entries each space gained to ``counts[ADDED]``;
    returns the total. ``counts`` is one table so that a call unboxes one array, not four.
    """
    return _append(outcomes, reached, start, origin, points, sizes, starts, origins, True, counts)


@njit(cache=True)
def append_plain_entries(
    outcomes: np.ndarray,
    reached: np.ndarray,
    start: int,
    points: tuple[np.ndarray, ...],
    sizes: tuple[np.ndarray, ...],
    starts: tuple[np.ndarray, ...],
    counts: np.ndarray,
) -> int:
    """``append_entries`` for a memory keeping no origins: the same writes but the origins',
    with a tuple of arrays fewer to unbox at each call."""
    return _append(outcomes, reached, start, -1, points, sizes, starts, starts, False, counts)


@njit(cache=True)
def _append(
    outcomes: np.ndarray,
    reached: np.ndarray,
    start: int,
    origin: int,
    points: tuple[np.ndarray, ...],
    sizes: tuple[np.ndarray, ...],
    starts: tuple[np.ndarray, ...],
    origins: tuple[np.ndarray, ...],
    keep_origins: bool,
    counts: np.ndarray,
) -> int:
    n = reached.shape[0]
    total = 0
    for i in range(reached.shape[1]):
        p = points[i]
        dim = p.shape[1]
        at = counts[LENGTH, i]
        o = counts[OFFSET, i]
        m = 0
        for k in range(n):
            if not reached[k, i]:
                continue
            r = at + m
            for c in range(dim):
                p[r, c] = outcomes[k, o + c]
            sizes[i][r] = k + 1
            starts[i][r] = start
            if keep_origins:
                origins[i][r] = origin if k == n - 1 else -1
            if m == 0 and (counts[MIN_SIZE, i] == 0 or k + 1 < counts[MIN_SIZE, i]):
                counts[MIN_SIZE, i] = k + 1
            m += 1
        counts[LENGTH, i] = at + m
        counts[ADDED, i] = m
        total += m
    return total


def warm() -> None:
    """Compile (or load from the cache) both writers, through the memories that call them."""
    from worker.learners.memory import EpisodicMemory  # the memory imports this module
    from worker.world.spaces import SPACES, TOTAL_DIM

    reached = np.ones((2, len(SPACES)), dtype=np.bool_)
    for origins in (True, False):
        memory = EpisodicMemory(SPACES, 1.2, 13, track_origins=origins)
        memory.add(np.zeros((2, 13)), np.zeros((2, TOTAL_DIM)), reached, 0)
