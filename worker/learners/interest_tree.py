"""One outcome space's partition into regions of interest (docs/model.md, "Interest model";
the progress measures: docs/progress.md).

A region is a box in normalized units. A tree keeps every point it was given, in arrival order:
coordinates, kind (a goal or an outcome), strategy, and value (already divided by the strategy's
cost). How a leaf's interest is computed from its points, how a full leaf is cut and which point
mode 3 aims at depend on the progress measure (``memory`` or ``sgim-acts``). A leaf holding more
than ``threshold`` points is cut in two; where no cut is allowed it waits for more points (and is
tried again at each new point).

The definitions are written first as plain functions on a leaf's points (``choose_cut``,
``competence_interest``, ``group_interests``, ``choose_competence_cut``: the tests' reference);
the trees below run them as compiled kernels on arrays, with the same sums in the same order,
so the bits are those of the definitions on every CPU (numba without fast-math, no BLAS).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence

import numpy as np
from numba import njit

from worker.learners.buffers import GROWTH, RowBuffer, grow
from worker.learners.config import Progress
from worker.numerics.array_table import ArrayTable, array1, array2

GOAL, OUTCOME = 0, 1
"""A point's kind: the goal of an episode, or an outcome it reached."""


def _candidates(
    coords: np.ndarray, lo: np.ndarray, hi: np.ndarray, min_width: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Candidate cut per dimension (the median of the points' coordinates; points ``< cut`` go
    left) and which are allowed: both sides hold a point and are at least ``min_width`` wide.
    Returns ``(cuts, left, n_left, n_right, ok)``, or ``None`` when no cut is allowed."""
    n = coords.shape[0]
    cuts = np.median(coords, axis=0)
    left = coords < cuts
    n_left = left.sum(axis=0)
    n_right = n - n_left
    ok = (n_left > 0) & (n_right > 0) & (cuts - lo >= min_width) & (hi - cuts >= min_width)
    if not ok.any():
        return None
    return cuts, left, n_left, n_right, ok


def _best(gap: np.ndarray, ok: np.ndarray, cuts: np.ndarray) -> tuple[int, float]:
    gap = np.where(ok, gap, -np.inf)
    dim = int(np.argmax(gap))  # first maximum: the lowest index among ties
    return dim, float(cuts[dim])


def choose_cut(
    coords: np.ndarray, interests: np.ndarray, lo: np.ndarray, hi: np.ndarray, min_width: float
) -> tuple[int, float] | None:
    """The ``memory`` measure's cut of a leaf: ``(dimension, cut)`` or ``None``.

    Among the allowed candidates, the largest ``|mean value left - mean value right|`` wins
    (all the points, whatever their kind and strategy); ties go to the lowest dimension.
    """
    found = _candidates(coords, lo, hi, min_width)
    if found is None:
        return None
    cuts, left, n_left, n_right, ok = found
    # Not ``interests @ left``: a matrix product goes to OpenBLAS, whose per-CPU kernels sum in
    # different orders; numpy's own reduction sums in one order on every CPU.
    sum_left = np.where(left, interests[:, None], 0.0).sum(axis=0)
    total = interests.sum()
    with np.errstate(invalid="ignore", divide="ignore"):
        gap = np.abs(sum_left / n_left - (total - sum_left) / n_right)
    return _best(gap, ok, cuts)


def plain_sum(values: Iterable[float]) -> float:
    """Left to right, each addition rounded: the sums every measure is defined with.

    Not the built-in ``sum``: from Python 3.12 it compensates the rounding (Neumaier), so the
    same points would give other bits on another interpreter; the compiled kernels add in this
    order on every one."""
    total = 0.0
    for v in values:
        total += v
    return total


def competence_interest(goals: Sequence[float], outcomes: Sequence[float]) -> float:
    """The ``sgim-acts`` interest of one strategy in one region: ``lp + nov``.

    ``goals``: the values (competences) of its last ``window`` goal points, in arrival order;
    ``lp = |mean(newer half) - mean(older half)|`` (the older half is the first ``len // 2``),
    0 under two points. ``outcomes``: the values (novelties) of its last ``window`` outcome
    points; ``nov`` their mean, 0 if none.
    """
    n = len(goals)
    lp = 0.0
    if n >= 2:
        v = list(goals)
        h = n // 2
        lp = abs(plain_sum(v[h:]) / (n - h) - plain_sum(v[:h]) / h)
    m = len(outcomes)
    return lp + (plain_sum(outcomes) / m if m else 0.0)


@njit(cache=True)
def _series_interests(
    values: np.ndarray, series: np.ndarray, groups: np.ndarray, n_strategies: int, window: int
) -> np.ndarray:
    """``group_interests``' loop, compiled: per group and strategy, the last ``window`` goals
    and outcomes gathered from the newest point back, then summed in arrival order."""
    n, n_groups = groups.shape
    out = np.zeros(n_groups)
    last = np.empty(window)  # newest first
    for g in range(n_groups):
        for s in range(n_strategies):
            terms = np.zeros(2)
            for kind in range(2):
                m = 0
                for i in range(n - 1, -1, -1):
                    if m < window and groups[i, g] and series[i] == 2 * s + kind:
                        last[m] = values[i]
                        m += 1
                if kind == 0:
                    if m >= 2:
                        h = m // 2
                        old = 0.0
                        for j in range(m - 1, m - h - 1, -1):
                            old += last[j]
                        new = 0.0
                        for j in range(m - h - 1, -1, -1):
                            new += last[j]
                        terms[0] = abs(new / (m - h) - old / h)
                elif m > 0:
                    total = 0.0
                    for j in range(m - 1, -1, -1):
                        total += last[j]
                    terms[1] = total / m
            out[g] += terms[0] + terms[1]
    return out


def group_interests(
    values: np.ndarray,
    strategies: np.ndarray,
    kinds: np.ndarray,
    groups: np.ndarray,
    n_strategies: int,
    window: int,
) -> np.ndarray:
    """``competence_interest`` summed over strategies, for several groups of points at once.

    ``groups`` is ``(n, G)`` boolean: column ``g`` selects the points (in arrival order) of group
    ``g``. Returns ``(G,)``. Compiled (numba, no fast-math): every sum runs in arrival order as
    ``competence_interest``'s do, so a group's interest has the same bits as the leaf holding
    exactly those points would have, on every CPU.
    """
    series = (2 * strategies.astype(np.int64) + kinds).astype(np.int64)
    return _series_interests(
        np.ascontiguousarray(values, dtype=np.float64),
        series,
        np.ascontiguousarray(groups, dtype=np.bool_),
        int(n_strategies),
        int(window),
    )


def choose_competence_cut(
    coords: np.ndarray,
    values: np.ndarray,
    strategies: np.ndarray,
    kinds: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    min_width: float,
    n_strategies: int,
    window: int,
) -> tuple[int, float] | None:
    """The ``sgim-acts`` measure's cut of a leaf: ``(dimension, cut)`` or ``None``.

    The same candidates as ``choose_cut``; each side's interest is the sum over strategies of
    ``competence_interest`` on that side's points of that strategy; the dimension kept is the
    allowed one where the two sides' interests differ most (ties: the lowest).
    """
    found = _candidates(coords, lo, hi, min_width)
    if found is None:
        return None
    cuts, left, _, _, ok = found
    d = coords.shape[1]
    sides = np.concatenate([left, ~left], axis=1)
    interest = group_interests(values, strategies, kinds, sides, n_strategies, window)
    return _best(np.abs(interest[:d] - interest[d:]), ok, cuts)


# -- the compiled trees ---------------------------------------------------------------------------
#
# A tree is arrays, not objects (docs/model.md, "Interest model"): a Python leaf with deque
# windows and a list of its points' numbers cost ~9 KB and ~10 us a point; these arrays cost
# 17 bytes a point (and the coordinates of a point of its own) and ~110 a node, and adding a
# point is one compiled call.
#
# Points (arrival order): ``values (n,)``, ``point_series (n,)`` int8, ``prev (n,)`` int32 and
# ``refs (n,)`` int32: the point's series, the previous point of the same leaf and series (-1
# for none), and where its coordinates are. A series is a strategy and a kind,
# ``2 * strategy + kind`` (one int8: at most ``MAX_STRATEGIES`` strategies; the state keeps the
# two, ``interest_model_state``). Each series of a leaf is a list linked from its newest point
# back, so a window (a series' last points) is at most ``window`` steps whatever the leaf's size;
# the leaf's points in arrival order (for a split) are its series' lists merged, newest (largest
# number) first, and reversed (``_point_ids``): a point is in exactly one series.
#
# Coordinates: a point given by value (a goal) has a row of its own, ``own (r, dim)``, and
# ``refs`` is ``-1 - r``; an outcome point given as a row of the tree's source (``attach``: the
# episodic memory's raw outcomes of the space, rows that never change) keeps only that row's
# number, and its normalized coordinates are computed again from the row, by the same kernel
# as at its insert (``_normalize``), whenever a split or an aim reads them (``_coords_of``).
# Outcome points are three quarters of a tree's points, and their copies were the largest part
# of the trees' memory; reading a row again costs a split a few divisions a point.
#
# Nodes: ``lo``, ``hi`` (normalized bounds), ``cuts (m,)`` and ``nodes (m, 6 + 2 * strategies)``
# int32: left child, right child (-1 for a leaf), cut dimension, point count, slot in the interest
# model's table, its floor's row plus one (0: none kept), then the newest point of each series
# (the leaf's newest point is the largest of those; the state stores it as a column of its own,
# ``interest_model_state``).
#
# The floor of a leaf whose cut was refused: per dimension, its least coordinate and how many of
# its points have it (``floor``, ``floor_n``: a row of their own per floored leaf, a few in a
# thousand leaves), kept exact point by point from then on. A median equal to the least value
# leaves no point on the left (``_candidates``' ``n_left > 0``): while more than half the points
# of every dimension sit on the floor, no cut is allowed, and the refusal is known without
# computing the cut. Leaves of equal points (an outcome space's resting value) grow to
# thousands of points; trying their cut at every point grew with them.

LEFT, RIGHT, DIM, COUNT, SLOT, FLOORED, SERIES = 0, 1, 2, 3, 4, 5, 6
MEMORY, SGIM_ACTS = 0, 1
MEASURES: dict[str, int] = {"memory": MEMORY, "sgim-acts": SGIM_ACTS}
MAX_STRATEGIES = 64  # a series, ``2 * strategy + kind``, is one int8
NORMALIZED = np.empty((0, 0))
"""``insert``'s bounds for a point already in normalized units (no rows: nothing to scale)."""


@njit(cache=True)
def _descend(x: np.ndarray, nodes: np.ndarray, cuts: np.ndarray) -> int:
    node = 0
    while nodes[node, LEFT] >= 0:
        node = nodes[node, LEFT] if x[nodes[node, DIM]] < cuts[node] else nodes[node, RIGHT]
    return int(node)


@njit(cache=True)
def _sum_oldest_first(newest_first: np.ndarray, start: int, stop: int) -> float:
    """``plain_sum(v[start:stop])`` of the series ``v`` in arrival order, from its newest-first
    copy."""
    m = newest_first.shape[0]
    total = 0.0
    for j in range(start, stop):
        total += newest_first[m - 1 - j]
    return total


@njit(cache=True)
def _window(node: int, series: int, nodes: np.ndarray, prev: np.ndarray, out: np.ndarray) -> int:
    """The last ``len(out)`` point numbers of one series of a leaf, newest first; their count."""
    m = 0
    k = nodes[node, SERIES + series]
    while k >= 0 and m < out.shape[0]:
        out[m] = k
        m += 1
        k = prev[k]
    return m


@njit(cache=True)
def _strategy_window(
    node: int, strategy: int, nodes: np.ndarray, prev: np.ndarray, out: np.ndarray
) -> int:
    """The last ``len(out)`` point numbers of a strategy in a leaf, goals and outcomes merged
    (newest first: the larger number first); their count."""
    m = 0
    g = nodes[node, SERIES + 2 * strategy + GOAL]
    o = nodes[node, SERIES + 2 * strategy + OUTCOME]
    while (g >= 0 or o >= 0) and m < out.shape[0]:
        if g > o:
            out[m] = g
            g = prev[g]
        else:
            out[m] = o
            o = prev[o]
        m += 1
    return m


@njit(cache=True)
def _series_values(
    node: int, series: int, nodes: np.ndarray, prev: np.ndarray, values: np.ndarray, out: np.ndarray
) -> int:
    """The values of ``_window``'s points (newest first) into ``out``; their count."""
    m = 0
    k = nodes[node, SERIES + series]
    while k >= 0 and m < out.shape[0]:
        out[m] = values[k]
        m += 1
        k = prev[k]
    return m


@njit(cache=True)
def _strategy_values(
    node: int,
    strategy: int,
    nodes: np.ndarray,
    prev: np.ndarray,
    values: np.ndarray,
    out: np.ndarray,
) -> int:
    """The values of ``_strategy_window``'s points (newest first) into ``out``; their count."""
    m = 0
    g = nodes[node, SERIES + 2 * strategy + GOAL]
    o = nodes[node, SERIES + 2 * strategy + OUTCOME]
    while (g >= 0 or o >= 0) and m < out.shape[0]:
        if g > o:
            out[m] = values[g]
            g = prev[g]
        else:
            out[m] = values[o]
            o = prev[o]
        m += 1
    return m


@njit(cache=True)
def _mean_oldest_first(newest_first: np.ndarray, m: int) -> float:
    """The mean of ``newest_first[:m]`` summed oldest first, 0 if empty."""
    total = 0.0
    for j in range(m - 1, -1, -1):
        total += newest_first[j]
    return total / m if m else 0.0


@njit(cache=True)
def _interest(
    node: int,
    strategy: int,
    nodes: np.ndarray,
    values: np.ndarray,
    prev: np.ndarray,
    measure: int,
    window: int,
) -> float:
    """A leaf's interest for ``strategy``: ``memory``, the mean of its last ``window`` points of
    that strategy; ``sgim-acts``, ``competence_interest`` of its last ``window`` goal and
    outcome points of that strategy. Same sums in the same order as those definitions; the
    windows' values gathered into one buffer (an insert's only allocation)."""
    last = np.empty(window)  # a window's values, newest first
    if measure == MEMORY:
        m = _strategy_values(node, strategy, nodes, prev, values, last)
        return _mean_oldest_first(last, m)
    n = _series_values(node, 2 * strategy + GOAL, nodes, prev, values, last)
    lp = 0.0
    if n >= 2:
        g = last[:n]
        h = n // 2
        new = _sum_oldest_first(g, h, n) / (n - h)
        lp = abs(new - _sum_oldest_first(g, 0, h) / h)
    m = _series_values(node, 2 * strategy + OUTCOME, nodes, prev, values, last)
    return lp + _mean_oldest_first(last, m)


@njit(cache=True)
def _link(k: int, node: int, point_series: np.ndarray, prev: np.ndarray, nodes: np.ndarray) -> None:
    """Make point ``k`` the newest of leaf ``node`` and of its series there."""
    series = SERIES + point_series[k]
    prev[k] = nodes[node, series]
    nodes[node, series] = k
    nodes[node, COUNT] += 1


@njit(cache=True)
def _normalize(point: np.ndarray, bounds: np.ndarray, x: np.ndarray) -> None:
    """``x`` = ``point`` normalized as ``Metric.normalize`` does it, ``(point - lo) / width``
    when ``bounds`` has those two rows (a raw point), then clipped to the unit box as
    ``np.minimum(np.maximum(point, 0.0), 1.0)`` does it: NaN kept, a zero of either sign made
    ``0.0``. One function for the insert and for every later read of a source row's point, so
    that both give the same bits."""
    raw = bounds.shape[0] > 0
    for j in range(point.shape[0]):
        p = (point[j] - bounds[0, j]) / bounds[1, j] if raw else point[j]
        p = p if p > 0.0 or np.isnan(p) else 0.0  # np.maximum(-0.0, 0.0) is 0.0
        x[j] = p if p < 1.0 or np.isnan(p) else 1.0


@njit(cache=True)
def _coords_of(
    ids: np.ndarray, own: np.ndarray, refs: np.ndarray, source: np.ndarray, bounds: np.ndarray
) -> np.ndarray:
    """The normalized coordinates of points ``ids``, one row each: an own row copied, a source
    row normalized again with the source's ``bounds`` (``_normalize``, as when it was
    inserted)."""
    out = np.empty((ids.shape[0], own.shape[1]))
    for i in range(ids.shape[0]):
        r = refs[ids[i]]
        if r < 0:
            out[i] = own[-1 - r]
        else:
            _normalize(source[r], bounds, out[i])
    return out


@njit(cache=True)
def _insert(
    point: np.ndarray,
    bounds: np.ndarray,
    value: float,
    strategy: int,
    kind: int,
    k: int,
    ref: int,
    own: np.ndarray,
    values: np.ndarray,
    point_series: np.ndarray,
    prev: np.ndarray,
    refs: np.ndarray,
    nodes: np.ndarray,
    cuts: np.ndarray,
    floor: np.ndarray,
    floor_n: np.ndarray,
    scratch: np.ndarray,
    table: np.ndarray,
    measure: int,
    window: int,
    threshold: int,
) -> tuple[int, bool]:
    """Store point ``k`` (its rows have room) and link it into its leaf, whose interest for
    ``strategy`` goes to ``table[slot, strategy]``. Returns the leaf and whether it is due a cut:
    more than ``threshold`` points, and no floor showing that no cut is allowed.

    ``ref`` is what ``refs[k]`` keeps: a source row (the point is that row, normalized into
    ``scratch`` and read back from the row when needed) or ``-1 - r`` for own row ``r``, where
    the normalized point is written.

    ``point`` is normalized, or raw when ``bounds`` has rows, ``lo`` and ``width`` (one array:
    each array argument costs the call ~800 instructions): then normalized first as
    ``Metric.normalize`` does it, ``(point - lo) / width``, so that one call per point does what
    the caller's numpy did. Then clipped to the unit box as
    ``np.minimum(np.maximum(point, 0.0), 1.0)`` does it: NaN kept, a zero of either sign made
    ``0.0``."""
    x = own[-1 - ref] if ref < 0 else scratch  # written in place: no array of its own
    _normalize(point, bounds, x)
    values[k] = value
    point_series[k] = 2 * strategy + kind
    refs[k] = ref
    leaf = _descend(x, nodes, cuts)
    _link(k, leaf, point_series, prev, nodes)
    refused = False
    f = nodes[leaf, FLOORED] - 1  # the leaf's floor row, -1 for none
    if f >= 0:
        n = nodes[leaf, COUNT]
        refused = True
        for j in range(x.shape[0]):
            if x[j] == floor[f, j]:
                floor_n[f, j] += 1
            elif x[j] < floor[f, j]:
                floor[f, j] = x[j]
                floor_n[f, j] = 1
            if 2 * floor_n[f, j] <= n:  # the median may be above the floor here
                refused = False
    interest = _interest(leaf, strategy, nodes, values, prev, measure, window)
    if nodes[leaf, SLOT] >= 0:
        table[nodes[leaf, SLOT], strategy] = interest
    return leaf, not refused and nodes[leaf, COUNT] > threshold


# The arrays ``RegionTree.bind`` puts in its table for ``_insert_bound``, in ``_insert``'s order.
_BOUND_LAYOUT = (
    (np.float64, 2),  # own
    (np.float64, 1),  # values
    (np.int8, 1),  # point_series
    (np.int32, 1),  # prev
    (np.int32, 1),  # refs
    (np.int32, 2),  # nodes
    (np.float64, 1),  # cuts
    (np.float64, 2),  # floor
    (np.int32, 2),  # floor_n
    (np.float64, 1),  # scratch
)


@njit(cache=True)
def _insert_bound(
    point: np.ndarray,
    bounds: np.ndarray,
    value: float,
    strategy: int,
    kind: int,
    k: int,
    ref: int,
    t: np.ndarray,
    table: np.ndarray,
    measure: int,
    window: int,
    threshold: int,
) -> tuple[int, bool]:
    """``_insert`` with the tree's ten arrays taken from the table ``t`` of ``_BOUND_LAYOUT``
    (``worker.numerics.array_table``: numba unboxes each array argument, ~800 instructions)."""
    return _insert(
        point,
        bounds,
        value,
        strategy,
        kind,
        k,
        ref,
        array2(t, 0, np.float64),
        array1(t, 1, np.float64),
        array1(t, 2, np.int8),
        array1(t, 3, np.int32),
        array1(t, 4, np.int32),
        array2(t, 5, np.int32),
        array1(t, 6, np.float64),
        array2(t, 7, np.float64),
        array2(t, 8, np.int32),
        array1(t, 9, np.float64),
        table,
        measure,
        window,
        threshold,
    )


@njit(cache=True)
def pick(table: np.ndarray, target: float, sums: np.ndarray) -> int:
    """``np.searchsorted(np.cumsum(table), target, side="right")``: numpy's binary search (NaN
    sorts last), whatever the signs, on the same sequential sums (into ``sums``, scratch at least
    as long as ``table``); without the two calls' allocations and overhead. A sum is computed
    once the search first reaches it: the sums past its last probe, never read, are not."""
    n = table.shape[0]
    done = 0  # sums[:done] are computed
    total = 0.0
    lo, hi = 0, n
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        while done <= mid:
            total += table[done]
            sums[done] = total
            done += 1
        v = sums[mid]
        if target < v or (v != v and target == target):  # numpy's less(target, v)
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit(cache=True)
def _block_sum(a: np.ndarray, start: int, n: int) -> float:
    """numpy's pairwise sum (``DOUBLE_pairwise_sum``) of a block ``a[start:start + n]`` of at
    most 128 terms: under 8, left to right from -0.0; else eight running sums over the
    multiples of 8, added as ``((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))``, then the
    rest in order."""
    res = -0.0
    if n < 8:
        for i in range(start, start + n):
            res += a[i]
        return res
    r0: float = a[start]
    r1: float = a[start + 1]
    r2: float = a[start + 2]
    r3: float = a[start + 3]
    r4: float = a[start + 4]
    r5: float = a[start + 5]
    r6: float = a[start + 6]
    r7: float = a[start + 7]
    i = 8
    while i < n - n % 8:
        j = start + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[start + i]
        i += 1
    return res


@njit(cache=True)
def _first_half(n: int) -> int:
    """Where numpy's pairwise sum cuts ``n`` > 128 terms: half, less its remainder by 8."""
    h = n // 2
    return h - h % 8


@njit(cache=True)
def total(table: np.ndarray) -> float:
    """``table.sum()`` of a contiguous float vector, bit for bit: numpy's add reduction starts
    from its identity 0.0 and adds the pairwise sum of the whole vector (one inner loop: no
    buffering for a contiguous float64 input), which sums a block of up to 128 terms as
    ``_block_sum`` and a longer run as its two halves' sums added. One compiled call, where
    numpy's reduction costs ~9,000 instructions of set-up for a few hundred additions.

    The halves are walked with a stack, not by recursion: numba's cache does not load a
    recursive function safely."""
    n = table.shape[0]
    if n <= 128:
        return 0.0 + _block_sum(table, 0, n)
    # Frames: a run's start and length, and its first half's sum once known (``done``).
    starts = np.empty(64, np.int64)
    lengths = np.empty(64, np.int64)
    firsts = np.empty(64)
    done = np.zeros(64, np.bool_)
    top = 0
    starts[0], lengths[0] = 0, n
    while True:
        start, length = starts[top], lengths[top]
        if length > 128:  # descend into its first half
            top += 1
            starts[top], lengths[top], done[top] = start, _first_half(length), False
            continue
        v = _block_sum(table, start, length)
        top -= 1
        while top >= 0 and done[top]:  # a second half: its run's sum is complete
            v = firsts[top] + v
            top -= 1
        if top < 0:
            return 0.0 + v
        firsts[top], done[top] = v, True  # a first half: the second is next
        h = _first_half(lengths[top])
        starts[top + 1], lengths[top + 1], done[top + 1] = starts[top] + h, lengths[top] - h, False
        top += 1


@njit(cache=True)
def _in_box(node: int, lo: np.ndarray, hi: np.ndarray, u: np.ndarray) -> None:
    """``u = lo[node] + u * (hi[node] - lo[node])`` in place, element by element as numpy
    computes it (no fused multiply-add: numba without fast-math); in place, so that the call
    makes no array of its own."""
    for j in range(u.shape[0]):
        u[j] = lo[node, j] + u[j] * (hi[node, j] - lo[node, j])


@njit(cache=True)
def _aim(x: np.ndarray, noise: np.ndarray, node: int, lo: np.ndarray, hi: np.ndarray) -> None:
    """``noise = np.clip(x + noise, lo[node], hi[node])`` in place: numpy's clip of
    floats, the maximum with ``lo`` then the minimum with ``hi``, each keeping a NaN of its
    first operand and otherwise the second operand unless the first is strictly beyond it (so
    ``clip(-0.0, 0.0, 1.0)`` is ``0.0``)."""
    for j in range(noise.shape[0]):
        a = x[j] + noise[j]
        b = lo[node, j]
        m = a if np.isnan(a) or a > b else b
        c = hi[node, j]
        noise[j] = m if np.isnan(m) or m < c else c


@njit(cache=True)
def _keep_floor(
    node: int, c: np.ndarray, nodes: np.ndarray, floor: np.ndarray, floor_n: np.ndarray, row: int
) -> None:
    """Start keeping a leaf's floor (its cut was just refused; ``c``: its points' coordinates,
    ``_coords_of``) in floor row ``row``, which has room."""
    for j in range(c.shape[1]):
        least = np.inf
        count = 0
        for i in range(c.shape[0]):
            if c[i, j] < least:
                least, count = c[i, j], 1
            elif c[i, j] == least:
                count += 1
        floor[row, j] = least
        floor_n[row, j] = count
    nodes[node, FLOORED] = row + 1


@njit(cache=True)
def _point_ids(node: int, nodes: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """A leaf's point numbers in arrival order: its series' lists merged, the newest (largest
    number) of their heads taken at each step, from the last place back."""
    n = nodes[node, COUNT]
    out = np.full(n, -1, np.int64)
    heads = nodes[node, SERIES:].copy()
    for i in range(n - 1, -1, -1):
        s = 0
        for j in range(1, heads.shape[0]):
            if heads[j] > heads[s]:
                s = j
        k = heads[s]
        if k < 0:  # lists shorter than the count: a restored state's, refused (``leaf_prev``)
            break
        out[i] = k
        heads[s] = prev[k]
    return out


@njit(cache=True)
def leaf_prev(nodes: np.ndarray, n_nodes: int, prev: np.ndarray, n_points: int) -> np.ndarray:
    """Each point's previous point of its leaf in arrival order (-1 for a leaf's first): the
    link the state's format holds (``interest_model_state``), which the tree derives from its
    series' lists rather than keeps. A point no leaf lists, or one listed twice, is -2: a tree
    whose counts and lists disagree (only a restored state's can)."""
    out = np.full(n_points, -2, np.int32)
    for node in range(n_nodes):
        if nodes[node, LEFT] < 0 and nodes[node, COUNT] > 0:
            ids = _point_ids(node, nodes, prev)
            for i in range(ids.shape[0]):
                k = ids[i]
                if k < 0:
                    break
                out[k] = (ids[i - 1] if i else -1) if out[k] == -2 else -3
    for k in range(n_points):
        if out[k] < -1:
            out[k] = -2
    return out


@njit(cache=True)
def _median(column: np.ndarray) -> float:
    """``np.median`` of a column: the middle value, or the mean of the two; NaN if any is."""
    s = np.sort(column)  # NaN last
    n = s.shape[0]
    if np.isnan(s[n - 1]):
        return np.nan
    if n % 2:
        return float(s[n // 2])
    return float((s[n // 2 - 1] + s[n // 2]) / 2.0)


@njit(cache=True)
def _competence_cut(
    ids: np.ndarray,
    c: np.ndarray,
    values: np.ndarray,
    point_series: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    min_width: float,
    n_strategies: int,
    window: int,
) -> tuple[int, float]:
    """``choose_competence_cut`` of the leaf holding ``ids`` (``c``: their coordinates,
    ``_coords_of``), compiled: ``(dim, cut)``, dim -1 when no cut is allowed. Same candidates,
    same interests (``_series_interests``), same first maximum (``np.argmax``: a NaN wins, else
    the first of equal maxima)."""
    n = ids.shape[0]
    d = c.shape[1]
    v = np.empty(n)
    series = np.empty(n, np.int64)
    for i in range(n):
        v[i] = values[ids[i]]
        series[i] = point_series[ids[i]]
    cut_at = np.empty(d)
    sides = np.zeros((n, 2 * d), np.bool_)
    ok = np.zeros(d, np.bool_)
    any_ok = False
    for j in range(d):
        cut_at[j] = _median(c[:, j])
        n_left = 0
        for i in range(n):
            below = c[i, j] < cut_at[j]
            sides[i, j] = below
            sides[i, d + j] = not below
            if below:
                n_left += 1
        ok[j] = (
            n_left > 0
            and n - n_left > 0
            and cut_at[j] - lo[j] >= min_width
            and hi[j] - cut_at[j] >= min_width
        )
        any_ok = any_ok or ok[j]
    if not any_ok:
        return -1, 0.0
    interest = _series_interests(v, series, sides, n_strategies, window)
    best, best_gap = 0, -np.inf
    for j in range(d):
        gap = abs(interest[j] - interest[d + j]) if ok[j] else -np.inf
        if np.isnan(gap):
            return j, cut_at[j]
        if j == 0 or gap > best_gap:
            best, best_gap = j, gap
    return best, cut_at[best]


@njit(cache=True)
def _hand_down(
    node: int,
    ids: np.ndarray,
    c: np.ndarray,
    dim: int,
    cut: float,
    left: int,
    right: int,
    point_series: np.ndarray,
    prev: np.ndarray,
    nodes: np.ndarray,
    cuts: np.ndarray,
) -> None:
    """Cut ``node`` at ``c[:, dim] < cut`` (left; ``c``: the coordinates of its points ``ids``):
    its points go to its two (new, empty) children in arrival order, and it becomes an inner
    node."""
    for i in range(ids.shape[0]):
        _link(ids[i], left if c[i, dim] < cut else right, point_series, prev, nodes)
    nodes[node, LEFT], nodes[node, RIGHT], nodes[node, DIM] = left, right, dim
    nodes[node, COUNT], nodes[node, FLOORED] = 0, 0  # its floor row, if any, is not read again
    nodes[node, SERIES:] = -1
    cuts[node] = cut


@njit(cache=True)
def _child_interests(
    left: int,
    right: int,
    nodes: np.ndarray,
    values: np.ndarray,
    prev: np.ndarray,
    measure: int,
    window: int,
    n_strategies: int,
) -> np.ndarray:
    """The interest rows of a split's two children (``_interest`` of each strategy)."""
    out = np.empty((2, n_strategies))
    for s in range(n_strategies):
        out[0, s] = _interest(left, s, nodes, values, prev, measure, window)
        out[1, s] = _interest(right, s, nodes, values, prev, measure, window)
    return out


@njit(cache=True)
def _split_competence(
    leaf: int,
    first: int,
    own: np.ndarray,
    refs: np.ndarray,
    source: np.ndarray,
    bounds: np.ndarray,
    values: np.ndarray,
    point_series: np.ndarray,
    prev: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    nodes: np.ndarray,
    cuts: np.ndarray,
    floor: np.ndarray,
    floor_n: np.ndarray,
    floor_row: int,
    min_width: float,
    n_strategies: int,
    window: int,
) -> tuple[int, np.ndarray]:
    """A due leaf's split under ``sgim-acts``, whole, in one call: its points, its cut
    (``_competence_cut``); refused, its floor kept (once, in floor row ``floor_row``, which has
    room); else its children made at node rows
    ``first`` and ``first + 1`` (which have room: the boxes of ``RegionTree._split``, the rows
    of ``RegionTree._new_node``), its points handed down, and the children's interest rows.
    Returns ``(dim, rows)``, dim -1 when the cut is refused. One call where the same steps
    from Python cost some twenty calls of numba and numpy."""
    ids = _point_ids(leaf, nodes, prev)
    c = _coords_of(ids, own, refs, source, bounds)
    dim, cut = _competence_cut(
        ids, c, values, point_series, lo[leaf], hi[leaf], min_width, n_strategies, window
    )
    if dim < 0:
        if not nodes[leaf, FLOORED]:
            _keep_floor(leaf, c, nodes, floor, floor_n, floor_row)
        return -1, np.empty((0, n_strategies))
    left, right = first, first + 1
    for node in (left, right):
        lo[node] = lo[leaf]
        hi[node] = hi[leaf]
        nodes[node] = -1
        nodes[node, COUNT] = 0
        nodes[node, FLOORED] = 0
        cuts[node] = 0.0
    hi[left, dim] = cut
    lo[right, dim] = cut
    _hand_down(leaf, ids, c, dim, cut, left, right, point_series, prev, nodes, cuts)
    rows = _child_interests(left, right, nodes, values, prev, SGIM_ACTS, window, n_strategies)
    return dim, rows


@njit(cache=True)
def _best_point(
    node: int,
    strategy: int,
    nodes: np.ndarray,
    values: np.ndarray,
    prev: np.ndarray,
    measure: int,
    window: int,
) -> int:
    """Mode 3's point number in a leaf for ``strategy``, -1 if none. ``memory``: the highest
    value among all its points of the strategy (the oldest on ties; none above -inf: -1);
    ``sgim-acts``: among its last ``window`` outcome points of the strategy (the newest on
    ties). A NaN never wins."""
    best, best_value = -1, -np.inf
    if measure == MEMORY:
        ids = np.empty(nodes[node, COUNT], np.int64)
        m = _strategy_window(node, strategy, nodes, prev, ids)
        for j in range(m):  # newest to oldest, ``>=``: the oldest of ties
            v = values[ids[j]]
            if v > -np.inf and v >= best_value:
                best, best_value = ids[j], v
        return int(best)
    ids = np.empty(window, np.int64)
    m = _window(node, 2 * strategy + OUTCOME, nodes, prev, ids)
    for j in range(m):  # newest to oldest, ``>``: the newest of ties
        v = values[ids[j]]
        if (best < 0 and v >= best_value) or v > best_value:
            best, best_value = ids[j], v
    return int(best)


def warm() -> None:
    """Compile (or load from the cache) every kernel above, as a run would call them."""
    rng = np.random.default_rng(0)
    progress: Progress
    for progress in ("sgim-acts", "memory"):
        t = RegionTree(2, 2, window=3, threshold=4, min_width=0.0, progress=progress)
        source = RowBuffer((2,))
        source.extend(rng.random((12, 2)))
        t.attach(source, np.array([[0.0, 0.0], [1.0, 1.0]]))
        for i in range(24):
            x = np.array([0.5, 0.5]) if i < 12 else rng.random(2)
            t.insert(x, float(rng.random()), i % 2, i % 3 % 2)
            t.insert_row(i % 12, float(rng.random()), i % 2, OUTCOME)
        for leaf in t.leaf_nodes():
            k = t.best_index(leaf, 0)
            t.point_in(leaf, rng.random(2))
            if k >= 0:
                t.aim(leaf, k, rng.normal(0.0, 0.05, 2))
    pick(np.ones(3), 1.5, np.empty(3))
    total(np.ones(3))


_NOTHING_BOUND = ArrayTable((), ())  # a tree's table while its rows grow (``insert``)


class _Rows:
    """Growable rows of several arrays at once (one capacity test for all): the kernels write
    into the arrays' spare rows, so they are handed whole arrays, not the filled views."""

    __slots__ = ("arrays", "cap", "n")

    def __init__(self, *arrays: np.ndarray) -> None:
        self.arrays = list(arrays)
        self.cap = arrays[0].shape[0]
        self.n = 0

    def reserve(self, extra: int) -> bool:
        """Room for ``extra`` more rows; True if the arrays were replaced."""
        need = self.n + extra
        if need > self.cap:
            cap = max(need, int(GROWTH * self.cap))
            arrays = self.arrays
            for i in range(len(arrays)):
                arrays[i] = grow(arrays[i], cap, self.n)
            self.cap = cap
            return True
        return False


class Region:
    """A view of one node of a tree (tests and reports read leaves through it)."""

    __slots__ = ("node", "tree")

    def __init__(self, tree: RegionTree, node: int) -> None:
        self.tree = tree
        self.node = node

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Region) and (other.tree, other.node) == (self.tree, self.node)

    def __hash__(self) -> int:
        return hash((id(self.tree), self.node))

    def __repr__(self) -> str:
        return f"Region(node={self.node}, points={self.n_points})"

    def _child(self, column: int) -> Region | None:
        child = int(self.tree.nodes[self.node, column])
        return None if child < 0 else Region(self.tree, child)

    @property
    def left(self) -> Region | None:
        return self._child(LEFT)

    @property
    def right(self) -> Region | None:
        return self._child(RIGHT)

    @property
    def is_leaf(self) -> bool:
        return self.left is None

    @property
    def dim(self) -> int:
        return int(self.tree.nodes[self.node, DIM])

    @property
    def cut(self) -> float:
        return float(self.tree.cuts[self.node])

    @property
    def lo(self) -> np.ndarray:
        return self.tree.lo(self.node)

    @property
    def hi(self) -> np.ndarray:
        return self.tree.hi(self.node)

    @property
    def slot(self) -> int:
        return int(self.tree.nodes[self.node, SLOT])

    @property
    def n_points(self) -> int:
        return int(self.tree.nodes[self.node, COUNT])

    @property
    def ids(self) -> np.ndarray:
        """Its points' arrival numbers, in order."""
        return self.tree.point_ids(self.node)

    @property
    def coords(self) -> np.ndarray:
        return self.tree.coords_of(self.ids)

    @property
    def values(self) -> np.ndarray:
        out: np.ndarray = self.tree.values[self.ids]
        return out

    @property
    def strategies(self) -> np.ndarray:
        out: np.ndarray = self.tree.point_series[self.ids] >> 1
        return out

    @property
    def kinds(self) -> np.ndarray:
        out: np.ndarray = self.tree.point_series[self.ids] & 1
        return out

    def interest(self, strategy: int) -> float:
        return self.tree.interest(self.node, strategy)

    def best_point(self, strategy: int) -> np.ndarray | None:
        return self.tree.best_point(self.node, strategy)


class RegionTree:
    """The regions of one space, from the whole space (normalized ``[0, 1]^dim``) down; node 0
    is the root."""

    def __init__(
        self,
        dim: int,
        n_strategies: int,
        *,
        window: int,
        threshold: int,
        min_width: float,
        progress: Progress,
    ) -> None:
        self.dim = dim
        self.n_strategies = n_strategies
        self.window = window
        self.threshold = threshold
        self.min_width = min_width
        self.progress = progress
        self.measure = MEASURES[progress]
        if not 1 <= n_strategies <= MAX_STRATEGIES:
            raise ValueError(
                f"an interest tree takes 1 to {MAX_STRATEGIES} strategies, not {n_strategies}"
            )
        # Points: values, series, series link, and where the coordinates are (``refs``); the
        # own coordinates (goals, and points given without a source row) in rows of their own.
        self._points = _Rows(
            np.empty(64), np.empty(64, np.int8), np.empty(64, np.int32), np.empty(64, np.int32)
        )
        self._own = _Rows(np.empty((64, dim)))
        self._nodes = _Rows(
            np.empty((16, dim)),  # lo
            np.empty((16, dim)),  # hi
            np.empty((16, SERIES + 2 * n_strategies), np.int32),
            np.empty(16),  # cuts
        )
        # The floors of the leaves whose cut was refused (a few in a thousand), a row each.
        self._floors = _Rows(np.empty((4, dim)), np.empty((4, dim), np.int32))
        self._scratch = np.empty(dim)  # a source row's point, normalized for its insert
        self._source: RowBuffer | None = None
        self._source_bounds = NORMALIZED
        self._new_node(np.zeros(dim), np.ones(dim))
        self.bind()
        self._no_table = np.zeros((1, n_strategies))  # for a tree without a model's table
        self.split_rows = np.zeros((2, n_strategies))  # the last split's children's interests

    def attach(self, source: RowBuffer, bounds: np.ndarray) -> None:
        """Take ``source`` (raw points, ``(rows, dim)``, whose written rows never change: an
        episodic memory's outcomes of this space) as where ``insert_row``'s points are, with
        the ``(2, dim)`` ``bounds`` (``lo``, ``hi - lo``) that normalize them. The buffer is
        held, not its array: the array is read at each call, so that the source may grow (and
        give its old rows back, ``buffers.grow``) between calls."""
        self._source = source
        self._source_bounds = np.ascontiguousarray(bounds, dtype=np.float64)

    @property
    def source_rows(self) -> int:
        """How many rows the source has (0 without one)."""
        return 0 if self._source is None else len(self._source)

    def _source_rows(self) -> np.ndarray:
        return NORMALIZED if self._source is None else self._source.data

    def bind(self) -> None:
        """Take the arrays ``insert`` hands its kernel, in one table (whenever one of them is
        replaced: grown or restored), so that an insert neither gathers them one attribute at a
        time nor has numba unbox ten arrays (``_insert_bound``); the table holds them alive."""
        p, a, f = self._points.arrays, self._nodes.arrays, self._floors.arrays
        own = self._own.arrays[0]
        self._bound = ArrayTable(_BOUND_LAYOUT, (own, *p, a[2], a[3], f[0], f[1], self._scratch))

    # -- the arrays (whole: the rows past the filled ones are spare) ----------------------------
    @property
    def values(self) -> np.ndarray:
        return self._points.arrays[0]

    @property
    def point_series(self) -> np.ndarray:
        return self._points.arrays[1]

    @property
    def prev(self) -> np.ndarray:
        return self._points.arrays[2]

    @property
    def refs(self) -> np.ndarray:
        """Where each point's coordinates are: a source row (>= 0), or own row ``-1 - ref``."""
        return self._points.arrays[3]

    @property
    def own(self) -> np.ndarray:
        """The own coordinates' rows (``refs``)."""
        return self._own.arrays[0]

    @property
    def n_own(self) -> int:
        return self._own.n

    def coords_of(self, ids: np.ndarray) -> np.ndarray:
        """The normalized coordinates of points ``ids`` (a copy, one row each)."""
        out: np.ndarray = _coords_of(
            np.ascontiguousarray(ids, dtype=np.int64),
            self.own,
            self.refs,
            self._source_rows(),
            self._source_bounds,
        )
        return out

    @property
    def coords(self) -> np.ndarray:
        """Every point's normalized coordinates, ``(n_points, dim)`` (a copy: read for tests and
        reports, not by the kernels; the state keeps the own rows and the source rows)."""
        return self.coords_of(np.arange(self.n_points))

    def _point(self, k: int) -> np.ndarray:
        r = int(self.refs[k])
        if r < 0:
            own: np.ndarray = self.own[-1 - r]
            return own
        x = np.empty(self.dim)
        _normalize(self._source_rows()[r], self._source_bounds, x)
        return x

    @property
    def nodes(self) -> np.ndarray:
        return self._nodes.arrays[2]

    @property
    def cuts(self) -> np.ndarray:
        return self._nodes.arrays[3]

    @property
    def n_points(self) -> int:
        return self._points.n

    def lo(self, node: int) -> np.ndarray:
        lo: np.ndarray = self._nodes.arrays[0][node]
        return lo

    def hi(self, node: int) -> np.ndarray:
        hi: np.ndarray = self._nodes.arrays[1][node]
        return hi

    def _new_node(self, lo: np.ndarray, hi: np.ndarray) -> int:
        rows = self._nodes
        grown = rows.reserve(1)
        node = rows.n
        rows.arrays[0][node] = lo
        rows.arrays[1][node] = hi
        rows.arrays[2][node] = -1
        rows.arrays[2][node, COUNT] = rows.arrays[2][node, FLOORED] = 0
        rows.arrays[3][node] = 0.0
        rows.n = node + 1
        if grown:
            self.bind()
        return node

    # -- adding ---------------------------------------------------------------------------------
    def insert(
        self,
        x: np.ndarray,
        value: float,
        strategy: int,
        kind: int,
        table: np.ndarray | None = None,
        bounds: np.ndarray = NORMALIZED,
    ) -> tuple[int, tuple[int, int] | None]:
        """Add a point (normalized coordinates, clipped to the unit box; raw ones with the
        space's ``bounds``, the ``(2, dim)`` rows ``lo`` and ``hi - lo``, normalized by the
        same kernel), kept in an own row. Returns its leaf and,
        if the leaf split, its two children (the leaf is then inner). The leaf's new interest
        for ``strategy`` is written to ``table`` at the leaf's slot (``set_slot``)."""
        own = self._own
        if own.n == own.cap:
            self._bound = _NOTHING_BOUND  # its references would keep the old rows whole
            own.reserve(1)
            self.bind()
        r = own.n
        found = self._insert(x, bounds, value, strategy, kind, table, -1 - r)
        own.n = r + 1
        return found

    def insert_row(
        self, row: int, value: float, strategy: int, kind: int, table: np.ndarray | None = None
    ) -> tuple[int, tuple[int, int] | None]:
        """``insert`` of the source's raw point ``row`` (``attach``), normalized with the
        source's bounds; the tree keeps the row's number, not the coordinates, and reads them
        from the row again (through the same kernel: the same bits) when a split or an aim
        needs them. An interest tree's outcome points are the memory's outcome rows: keeping a
        number instead of a copy saves ``8 * dim - 4`` bytes a point."""
        source = self._source
        if source is None or not 0 <= row < len(source):
            raise IndexError(f"interest tree: no source row {row}")
        return self._insert(
            source.data[row], self._source_bounds, value, strategy, kind, table, row
        )

    def _insert(
        self,
        x: np.ndarray,
        bounds: np.ndarray,
        value: float,
        strategy: int,
        kind: int,
        table: np.ndarray | None,
        ref: int,
    ) -> tuple[int, tuple[int, int] | None]:
        if table is None:
            table = self._no_table
        points = self._points
        k = points.n
        if k == points.cap:
            self._bound = _NOTHING_BOUND
            points.reserve(1)
            self.bind()
        leaf, due = _insert_bound(
            x,
            bounds,
            value,
            strategy,
            kind,
            k,
            ref,
            self._bound.table,
            table,
            self.measure,
            self.window,
            self.threshold,
        )
        points.n = k + 1
        if due:
            return leaf, self._split(leaf)
        return leaf, None

    def add(
        self, x: np.ndarray, value: float, strategy: int, kind: int
    ) -> tuple[Region, tuple[Region, Region] | None]:
        """``insert``, answered with views: the leaf and its children if it split."""
        leaf, children = self.insert(x, value, strategy, kind)
        if children is None:
            return Region(self, leaf), None
        return Region(self, leaf), (Region(self, children[0]), Region(self, children[1]))

    def _split(self, leaf: int) -> tuple[int, int] | None:
        """Cut a due leaf, or refuse (keeping its floor); its children's interest rows are then
        ``split_rows`` (the model writes them to its table)."""
        floors = self._floors
        if self.measure == SGIM_ACTS:
            rows = self._nodes
            grown = rows.reserve(2)  # the children's rows, at the capacities two ``_new_node`` give
            grown = floors.reserve(1) or grown  # a floor row, in case the cut is refused
            a, f = rows.arrays, floors.arrays
            dim, interests = _split_competence(
                leaf,
                rows.n,
                self.own,
                self.refs,
                self._source_rows(),
                self._source_bounds,
                self.values,
                self.point_series,
                self.prev,
                a[0],
                a[1],
                a[2],
                a[3],
                f[0],
                f[1],
                floors.n,
                self.min_width,
                self.n_strategies,
                self.window,
            )
            if grown:
                self.bind()
            if dim < 0:
                if self.nodes[leaf, FLOORED] == floors.n + 1:  # its floor was kept just now
                    floors.n += 1
                return None
            left = rows.n
            rows.n = left + 2
            self.split_rows = interests
            return left, left + 1
        # The ``memory`` measure's cut (``sgim-acts`` cuts inside ``_split_competence``).
        ids = _point_ids(leaf, self.nodes, self.prev)
        c = self.coords_of(ids)
        found = choose_cut(c, self.values[ids], self.lo(leaf), self.hi(leaf), self.min_width)
        if found is None:
            if not self.nodes[leaf, FLOORED]:
                if floors.reserve(1):
                    self.bind()
                _keep_floor(leaf, c, self.nodes, floors.arrays[0], floors.arrays[1], floors.n)
                floors.n += 1
            return None
        dim, value = found
        lo, hi = self.lo(leaf).copy(), self.hi(leaf).copy()
        hi_left = hi.copy()
        hi_left[dim] = value
        lo_right = lo.copy()
        lo_right[dim] = value
        left = self._new_node(lo, hi_left)
        right = self._new_node(lo_right, hi)
        _hand_down(
            leaf,
            ids,
            c,
            dim,
            value,
            left,
            right,
            self.point_series,
            self.prev,
            self.nodes,
            self.cuts,
        )
        self.split_rows = _child_interests(
            left,
            right,
            self.nodes,
            self.values,
            self.prev,
            self.measure,
            self.window,
            self.n_strategies,
        )
        return left, right

    # -- reading --------------------------------------------------------------------------------
    def interest(self, node: int, strategy: int) -> float:
        return float(
            _interest(node, strategy, self.nodes, self.values, self.prev, self.measure, self.window)
        )

    def point_in(self, node: int, u: np.ndarray) -> np.ndarray:
        """``lo + u * (hi - lo)`` of a node's box (``u`` uniform in ``[0, 1)^dim``: a uniform
        draw in the box), written over ``u`` and returned."""
        a = self._nodes.arrays
        _in_box(node, a[0], a[1], u)
        return u

    def best_index(self, node: int, strategy: int) -> int:
        """Mode 3's point number for ``strategy`` (``best_point``'s), -1 if none."""
        return int(
            _best_point(
                node, strategy, self.nodes, self.values, self.prev, self.measure, self.window
            )
        )

    def aim(self, node: int, k: int, noise: np.ndarray) -> np.ndarray:
        """Point ``k`` moved by ``noise``, clipped to a node's box as ``np.clip`` does, written
        over ``noise`` and returned."""
        a = self._nodes.arrays
        _aim(self._point(k), noise, node, a[0], a[1])
        return noise

    def best_point(self, node: int, strategy: int) -> np.ndarray | None:
        """Mode 3's point for ``strategy`` (normalized coordinates), or ``None``."""
        k = _best_point(
            node, strategy, self.nodes, self.values, self.prev, self.measure, self.window
        )
        return None if k < 0 else self._point(k).copy()

    def point_ids(self, node: int) -> np.ndarray:
        ids: np.ndarray = _point_ids(node, self.nodes, self.prev)
        return ids

    def set_slot(self, node: int, slot: int) -> None:
        self.nodes[node, SLOT] = slot

    @property
    def root(self) -> Region:
        return Region(self, 0)

    def leaf_nodes(self) -> Iterator[int]:
        """Leaves in tree order (left before right, depth first)."""
        nodes = self.nodes
        stack = [0]
        while stack:
            node = stack.pop()
            if nodes[node, LEFT] < 0:
                yield node
            else:
                stack.append(int(nodes[node, RIGHT]))
                stack.append(int(nodes[node, LEFT]))

    def leaves(self) -> Iterator[Region]:
        for node in self.leaf_nodes():
            yield Region(self, node)
