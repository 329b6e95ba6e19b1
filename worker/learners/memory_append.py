"""The episodic memory's writes of one iteration, compiled: every space's entries in one call.

Why: ``EpisodicMemory.add`` runs every iteration of every learner, and written with numpy it was
a dozen small calls per space reached (the rows reaching it, their outcomes, sizes and starts,
four buffers extended): ~10-17 us an iteration, more than the arithmetic by far. Here one
compiled call walks the records once and writes each entry's outcome, size, start and origin
straight into the spaces' buffers, which the memory has made room for beforehand
(``append_entries``' arguments are those buffers' whole arrays, bound once per reallocation; the
starts' three arrays a space, in one table of their addresses).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from worker.learners.entry_starts import append_run
from worker.numerics.array_table import array1

# The rows of ``append_entries``' table of counters, one column per space.
OFFSET, LENGTH, MIN_SIZE, ADDED, RUNS = 0, 1, 2, 3, 4
# A space's entries in the table ``runs`` (``worker.numerics.array_table``): the three buffers of
# its starts (``entry_starts``), the runs, bits and ranks of space ``i`` at ``3 * i`` on.
STARTS_LAYOUT = ((np.int32, 1), (np.uint64, 1), (np.int32, 1))


@njit(cache=True)
def append_entries(
    outcomes: np.ndarray,
    reached: np.ndarray,
    start: int,
    origin: int,
    points: tuple[np.ndarray, ...],
    sizes: tuple[np.ndarray, ...],
    runs: np.ndarray,
    origins: tuple[np.ndarray, ...],
    counts: np.ndarray,
) -> int:
    """Append the entries of one executed policy (``n`` records) to every space it reached.

    Space ``i``'s entries are the records ``k`` reaching it, in order: raw outcome
    ``outcomes[k, o:o + dim_i]`` (``o = counts[OFFSET, i]``) to ``points[i]``, size ``k + 1``
    to ``sizes[i]``, and ``origin`` for the last record (-1 for the others) to ``origins[i]``,
    all from row ``counts[LENGTH, i]`` on (the buffers have room for ``n`` more rows each);
    their start, the policy's first primitive ``start``, as one run of the space's starts
    (``entry_starts.append_run``, run ``counts[RUNS, i]``; the table ``runs`` holds their
    arrays, ``STARTS_LAYOUT``). Advances ``counts[LENGTH]`` and ``counts[RUNS]``, lowers
    ``counts[MIN_SIZE]`` (the least size of a space's entries, 0 while it has none) and writes
    how many entries each space gained to ``counts[ADDED]``; returns the total. ``counts`` is
    one table so that a call unboxes one array, not five.
    """
    return _append(outcomes, reached, start, origin, points, sizes, runs, origins, True, counts)


@njit(cache=True)
def append_plain_entries(
    outcomes: np.ndarray,
    reached: np.ndarray,
    start: int,
    points: tuple[np.ndarray, ...],
    sizes: tuple[np.ndarray, ...],
    runs: np.ndarray,
    counts: np.ndarray,
) -> int:
    """``append_entries`` for a memory keeping no origins: the same writes but the origins',
    with a tuple of arrays fewer to unbox at each call."""
    return _append(outcomes, reached, start, -1, points, sizes, runs, sizes, False, counts)


@njit(cache=True)
def _append(
    outcomes: np.ndarray,
    reached: np.ndarray,
    start: int,
    origin: int,
    points: tuple[np.ndarray, ...],
    sizes: tuple[np.ndarray, ...],
    runs: np.ndarray,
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
            if keep_origins:
                origins[i][r] = origin if k == n - 1 else -1
            if m == 0 and (counts[MIN_SIZE, i] == 0 or k + 1 < counts[MIN_SIZE, i]):
                counts[MIN_SIZE, i] = k + 1
            m += 1
        if m:
            append_run(
                at,
                m,
                start,
                counts[RUNS, i],
                array1(runs, 3 * i, np.int32),
                array1(runs, 3 * i + 1, np.uint64),
                array1(runs, 3 * i + 2, np.int32),
            )
            counts[RUNS, i] += 1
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
