"""The memories' searches of a ``GroupedIndex`` called through one table of its arrays.

``search.forest_best_raw``, ``forest_nearest_mixed_raw`` and ``forest_knn_raw`` take an index's
points, groups, scaling and forest: 13 arrays, each unboxed by numba's dispatcher at every call
(``worker.numerics.array_table`` says what that costs). The index binds them once into a
``forest_table`` (again only when one is replaced: a rebuild, a buffer grown) and these entries
rebuild them from it and call the searches unchanged, so every answer is the search's own. A
query's own part (the query, the weights, the counts) stays ordinary arguments.

The groups are int16, int32 or int64 (``GroupedIndex``'s ``group_dtype``): the table says
which (``GROUP_BYTES``), and each entry calls the search's specialization for that dtype.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from worker.learners.nn import search
from worker.numerics.array_table import INTEGER, ArrayTable, array1, array2, array3, integer

# The entries of a forest table, in order.
DATA, LO, FACTOR, GROUPS, N_INDEXED = 0, 1, 2, 3, 4
NODES, SPLITS, PERM, TREES, BOXES, LEVELS, LEVEL_GROUPS = 5, 6, 7, 8, 9, 10, 11
PROBE, FSCR, ISCR, GROUP_BYTES = 12, 13, 14, 15

GROUP_DTYPES = (np.dtype(np.int16), np.dtype(np.int32), np.dtype(np.int64))


def _layout(group_dtype: np.dtype) -> tuple[tuple[type | np.dtype, int] | None, ...]:
    return (
        (np.float64, 2),  # data: the stored points, every row of the buffer
        (np.float64, 1),  # lo
        (np.float64, 1),  # factor
        (group_dtype, 1),  # groups, every row of the buffer
        INTEGER,  # n_indexed
        (np.int32, 2),  # nodes
        (np.float64, 1),  # splits
        (np.int32, 1),  # perm
        (np.int64, 2),  # trees
        (np.float64, 3),  # boxes
        (np.int64, 2),  # levels
        (np.int64, 2),  # level_groups
        INTEGER,  # probe
        (np.float64, 2),  # fscr
        (np.int64, 2),  # iscr
        INTEGER,  # group bytes
    )


_LAYOUTS = {dtype: _layout(dtype) for dtype in GROUP_DTYPES}


def forest_table(
    data: np.ndarray,
    lo: np.ndarray,
    factor: np.ndarray,
    groups: np.ndarray,
    n_indexed: int,
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    trees: np.ndarray,
    boxes: np.ndarray,
    levels: np.ndarray,
    level_groups: np.ndarray,
    probe: int,
    fscr: np.ndarray,
    iscr: np.ndarray,
) -> ArrayTable:
    """The table of ``search.forest_best_raw``'s leading arguments (in its order), for the
    entries below. Groups of another dtype than int16, int32 or int64 are refused."""
    layout = _LAYOUTS.get(groups.dtype)
    if layout is None:
        raise ValueError(f"groups of dtype {groups.dtype}: int16, int32 or int64 expected")
    values = (data, lo, factor, groups, n_indexed, nodes, splits, perm, trees, boxes, levels)
    tail = (level_groups, probe, fscr, iscr, groups.dtype.itemsize)
    return ArrayTable(layout, (*values, *tail))


@njit(cache=True, inline="always")
def _best(
    t: np.ndarray,
    groups: np.ndarray,
    n: int,
    weights: np.ndarray,
    raw: np.ndarray,
    max_group: int,
) -> tuple[float, float, int, float, int]:
    return search.forest_best_raw(
        array2(t, DATA, np.float64),
        array1(t, LO, np.float64),
        array1(t, FACTOR, np.float64),
        groups,
        integer(t, N_INDEXED),
        array2(t, NODES, np.int32),
        array1(t, SPLITS, np.float64),
        array1(t, PERM, np.int32),
        array2(t, TREES, np.int64),
        array3(t, BOXES, np.float64),
        array2(t, LEVELS, np.int64),
        array2(t, LEVEL_GROUPS, np.int64),
        integer(t, PROBE),
        array2(t, FSCR, np.float64),
        array2(t, ISCR, np.int64),
        n,
        weights,
        raw,
        max_group,
    )


@njit(cache=True)
def best_raw(
    t: np.ndarray, n: int, weights: np.ndarray, raw: np.ndarray, max_group: int
) -> tuple[float, float, int, float, int]:
    """``search.forest_best_raw`` of the forest table ``t``."""
    width = integer(t, GROUP_BYTES)
    if width == 2:
        return _best(t, array1(t, GROUPS, np.int16), n, weights, raw, max_group)
    if width == 4:
        return _best(t, array1(t, GROUPS, np.int32), n, weights, raw, max_group)
    return _best(t, array1(t, GROUPS, np.int64), n, weights, raw, max_group)


@njit(cache=True)
def nearest_mixed_raw(t: np.ndarray, n: int, raw: np.ndarray, boundary: int) -> float:
    """``search.forest_nearest_mixed_raw`` of the forest table ``t`` (no groups read)."""
    return search.forest_nearest_mixed_raw(
        array2(t, DATA, np.float64),
        array1(t, LO, np.float64),
        array1(t, FACTOR, np.float64),
        integer(t, N_INDEXED),
        array2(t, NODES, np.int32),
        array1(t, SPLITS, np.float64),
        array1(t, PERM, np.int32),
        array2(t, TREES, np.int64),
        array3(t, BOXES, np.float64),
        array2(t, LEVELS, np.int64),
        array2(t, FSCR, np.float64),
        array2(t, ISCR, np.int64),
        n,
        raw,
        boundary,
    )


@njit(cache=True, inline="always")
def _knn(
    t: np.ndarray, groups: np.ndarray, n: int, raw: np.ndarray, k: int, group: int
) -> tuple[np.ndarray, np.ndarray]:
    return search.forest_knn_raw(
        array2(t, DATA, np.float64),
        array1(t, LO, np.float64),
        array1(t, FACTOR, np.float64),
        groups,
        integer(t, N_INDEXED),
        array2(t, NODES, np.int32),
        array1(t, SPLITS, np.float64),
        array1(t, PERM, np.int32),
        array2(t, TREES, np.int64),
        array3(t, BOXES, np.float64),
        array2(t, LEVELS, np.int64),
        array2(t, LEVEL_GROUPS, np.int64),
        array2(t, FSCR, np.float64),
        array2(t, ISCR, np.int64),
        n,
        raw,
        k,
        group,
    )


@njit(cache=True)
def knn_raw(
    t: np.ndarray, n: int, raw: np.ndarray, k: int, group: int
) -> tuple[np.ndarray, np.ndarray]:
    """``search.forest_knn_raw`` of the forest table ``t``: arrays of its own (never a view of
    the table's arrays)."""
    width = integer(t, GROUP_BYTES)
    if width == 2:
        return _knn(t, array1(t, GROUPS, np.int16), n, raw, k, group)
    if width == 4:
        return _knn(t, array1(t, GROUPS, np.int32), n, raw, k, group)
    return _knn(t, array1(t, GROUPS, np.int64), n, raw, k, group)
