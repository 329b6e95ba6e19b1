"""Compiled searches of the nearest-neighbour index, answering exactly what scipy answered.

Why this module: the learners ask the episodic memory a few exact nearest-neighbour questions per
iteration, each of a handful of small k-d tree queries and brute-force scans. Through
``scipy.spatial.cKDTree.query`` and numpy, each such call costs a fixed 5-20 us of Python and
array overhead, more than the search itself; here a whole question (every level, every group,
the tail) costs one compiled call.

The answers must stay the same bit for bit, *ties included*: the memory holds many exact
duplicates (a procedure re-executes a stored prefix, whose entries then reappear with the same
outcomes and sizes, and an object left alone keeps its outcome across a policy's records), so
which of equal candidates a search returns decides which policy a learner reuses. Hence:

- the trees are scipy's (sliding midpoint, leaves of 16), built by ``build``, a compiled
  copy of ``cKDTree``'s build (``tree_arrays`` reads a real ``cKDTree``'s node table and point
  order from its ``__getstate__``: the tests' reference, and the batched queries'), and queried
  here by a line-for-line replica of scipy's ``query_single_point`` (ckdtree/src/query.cxx: the
  same node priority queue, the same neighbour heap and heapsort, the same pruning comparisons),
  for the Euclidean metric, ``eps = 0``, no periodic box;
- a tree sums the squared differences of a point in order (``sq_tree``, scipy's
  ``sqeuclidean_distance_double``, whose 4-way unrolled form is sequential below 8 dimensions);
  the brute-force scans used numpy's ``einsum("ij,ij->i")``, which accumulates even and odd
  components in two SIMD lanes and adds the lanes (``sq_lanes``, numpy's baseline 128-bit loop;
  checked equal to ``einsum`` for 1 to 7 dimensions by a test, as the indexes never have more).
  The two roundings differ in the last bit for some points; each search keeps the one its
  predecessor used.

The memories' indexes store their points raw (the outcomes they keep anyway) and the searches
scale each coordinate as they read it (``sq_tree_s``, ``sq_lanes_s``: ``(p - lo) * f``, the two
roundings of numpy's scaling, so the same bits as points scaled beforehand); ``tree_query`` and
the unscaled sums are the same searches with ``lo = 0``, ``f = 1``.

No fast-math, no parallel loop, no reduction whose order the compiler may change: the results
do not depend on the CPU (plain IEEE additions, multiplications, comparisons and square roots).
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

MAX_DIM = 7  # sq_lanes reproduces einsum up to here (numpy unrolls further from 8 on)

# Node table columns (int32): split dimension (-1 for a leaf), then a leaf's start and end in
# the point order or an inner node's two children (row numbers in the same table). A search reads
# a leaf's range and an inner node's children only, so they share columns: 12 bytes a node, not
# 20 (the forests are a fifth of a long run's memory).
SPLIT_DIM, START, END = range(3)
LESS, GREATER = START, END
NODE_COLUMNS = 3

_NODE = np.dtype(
    [
        ("split_dim", "<i8"),
        ("children", "<i8"),
        ("split", "<f8"),
        ("start_idx", "<i8"),
        ("end_idx", "<i8"),
        ("less", "<u8"),
        ("greater", "<u8"),
        ("_less", "<i8"),
        ("_greater", "<i8"),
    ]
)


def build_tree(points: np.ndarray) -> cKDTree:
    """The index's k-d tree over ``points`` (unbalanced and uncompacted: built about twice as
    fast as the default and queried as fast on these data)."""
    return cKDTree(points, leafsize=16, balanced_tree=False, compact_nodes=False)


def tree_arrays(tree: cKDTree) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(nodes (k, NODE_COLUMNS) int32, splits (k,), order (n,) int64, box (2, dim))`` of a
    built tree:
    its node table, the order of its points (positions in the data it was built on) and the
    data's bounds (mins, maxes), from scipy's pickled state (layout of ckdtree_decl.h's
    ``ckdtreenode``, nine 8-byte words a node; checked here, so a different layout fails loudly
    rather than searching wrongly). The table is read in place and converted by one compiled
    pass (``_node_table``): a rebuild converts every tree of a level."""
    # scipy-stubs leave cKDTree.__getstate__ untyped (object); it is a tuple at run time.
    state = cast("tuple[Any, ...]", tree.__getstate__())
    raw, n, maxes, mins, order = state[0], state[2], state[5], state[6], state[7]
    if raw.nbytes % _NODE.itemsize or raw.nbytes == 0 or _NODE.itemsize != 72:
        raise RuntimeError("scipy's cKDTree node layout is not the one nn.search reads")
    words = np.frombuffer(raw, dtype=np.int64).reshape(-1, 9)
    k = words.shape[0]
    nodes = np.empty((k, NODE_COLUMNS), dtype=np.int32)
    if not _node_table(words, tree.m, n, nodes):
        raise RuntimeError("scipy's cKDTree node layout is not the one nn.search reads")
    splits = np.frombuffer(raw, dtype=np.float64).reshape(-1, 9)[:, 2].copy()
    box = np.stack((np.asarray(mins, dtype=float), np.asarray(maxes, dtype=float)))
    return nodes, splits, np.asarray(order, dtype=np.int64), box


@njit(cache=True)
def _node_table(words: np.ndarray, m: int, n: int, nodes: np.ndarray) -> bool:
    """Node table columns from ``ckdtreenode`` words (split_dim, children, split, start_idx,
    end_idx, less, greater, _less, _greater); False where the table is not a tree of ``n``
    points in ``m`` dimensions."""
    k = words.shape[0]
    ok = words[0, 3] == 0 and words[0, 4] == n
    for r in range(k):
        sd = words[r, 0]
        nodes[r, SPLIT_DIM] = sd
        if sd == -1:
            nodes[r, START] = words[r, 3]
            nodes[r, END] = words[r, 4]
        else:
            nodes[r, LESS] = words[r, 7]
            nodes[r, GREATER] = words[r, 8]
            if words[r, 7] >= k or words[r, 8] >= k or words[r, 7] < 0 or words[r, 8] < 0:
                ok = False
        if sd < -1 or sd >= m:
            ok = False
    valid: bool = ok
    return valid


# -- distances -------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def sq_tree(points: np.ndarray, row: int, x: np.ndarray) -> float:
    """Squared distance as scipy's trees sum it (``sqeuclidean_distance_double``)."""
    m = x.shape[0]
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    i = 0
    while i + 4 <= m:
        d0 = points[row, i] - x[i]
        d1 = points[row, i + 1] - x[i + 1]
        d2 = points[row, i + 2] - x[i + 2]
        d3 = points[row, i + 3] - x[i + 3]
        a0 += d0 * d0
        a1 += d1 * d1
        a2 += d2 * d2
        a3 += d3 * d3
        i += 4
    s = a0 + a1 + a2 + a3
    while i < m:
        d = points[row, i] - x[i]
        s += d * d
        i += 1
    return s


@njit(cache=True, inline="always")
def sq_lanes(points: np.ndarray, row: int, x: np.ndarray) -> float:
    """Squared distance as ``np.einsum("ij,ij->i", diff, diff)`` sums it (two lanes)."""
    m = x.shape[0]
    even = 0.0
    odd = 0.0
    for k in range(0, m, 2):
        d = points[row, k] - x[k]
        even += d * d
    for k in range(1, m, 2):
        d = points[row, k] - x[k]
        odd += d * d
    return even + odd


@njit(cache=True, inline="always")
def sq_tree_s(points: np.ndarray, lo: np.ndarray, f: np.ndarray, row: int, x: np.ndarray) -> float:
    """``sq_tree`` of the point ``(points[row] - lo) * f`` (stored raw, scaled here: the
    same two roundings as numpy's ``(raw - lo) * factor``, so the same bits). The scans call
    ``sq_tree_q``, which writes the outcome spaces' dimensions out."""
    m = x.shape[0]
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    i = 0
    while i + 4 <= m:
        d0 = (points[row, i] - lo[i]) * f[i] - x[i]
        d1 = (points[row, i + 1] - lo[i + 1]) * f[i + 1] - x[i + 1]
        d2 = (points[row, i + 2] - lo[i + 2]) * f[i + 2] - x[i + 2]
        d3 = (points[row, i + 3] - lo[i + 3]) * f[i + 3] - x[i + 3]
        a0 += d0 * d0
        a1 += d1 * d1
        a2 += d2 * d2
        a3 += d3 * d3
        i += 4
    s = a0 + a1 + a2 + a3
    while i < m:
        d = (points[row, i] - lo[i]) * f[i] - x[i]
        s += d * d
        i += 1
    return s


@njit(cache=True, inline="always")
def sq_lanes_s(points: np.ndarray, lo: np.ndarray, f: np.ndarray, row: int, x: np.ndarray) -> float:
    """``sq_lanes`` of the point ``(points[row] - lo) * f`` (scaled as in ``sq_tree_s``;
    written out for dimensions 2, 3 and 4 in ``sq_lanes_q``)."""
    m = x.shape[0]
    even = 0.0
    odd = 0.0
    for k in range(0, m, 2):
        d = (points[row, k] - lo[k]) * f[k] - x[k]
        even += d * d
    for k in range(1, m, 2):
        d = (points[row, k] - lo[k]) * f[k] - x[k]
        odd += d * d
    return even + odd


@njit(cache=True, inline="always")
def _hoist(
    lo: np.ndarray, f: np.ndarray, x: np.ndarray
) -> tuple[float, float, float, float, float, float, float, float, float, float, float, float]:
    """``lo``, ``f`` and ``x``'s first four components as scalars (zeros past the dimension),
    read once per scan: a scan's loop stores to arrays, which the compiler cannot tell from
    these, so it would read them again for every point (a third of a point's loads)."""
    m = x.shape[0]
    l1 = lo[1] if m > 1 else 0.0
    l2 = lo[2] if m > 2 else 0.0
    l3 = lo[3] if m > 3 else 0.0
    f1 = f[1] if m > 1 else 0.0
    f2 = f[2] if m > 2 else 0.0
    f3 = f[3] if m > 3 else 0.0
    x1 = x[1] if m > 1 else 0.0
    x2 = x[2] if m > 2 else 0.0
    x3 = x[3] if m > 3 else 0.0
    return (lo[0], l1, l2, l3, f[0], f1, f2, f3, x[0], x1, x2, x3)


_Hoisted = tuple[float, float, float, float, float, float, float, float, float, float, float, float]


@njit(cache=True, inline="always")
def sq_tree_q(
    points: np.ndarray, lo: np.ndarray, f: np.ndarray, row: int, x: np.ndarray, q: _Hoisted
) -> float:
    """``sq_tree_s`` with ``q = _hoist(lo, f, x)``: the same operations in the same order,
    ``lo``, ``f`` and ``x`` read from ``q`` in dimensions 2, 3 and 4.

    The outcome spaces' dimensions (2, 3, 4) are written out: the same additions in the same
    order as ``sq_tree_s``'s general loops (whose zero starting sums add exact zeros), without
    their loop control, a sixth of a tree query's instructions."""
    m = x.shape[0]
    if m == 3:
        d0 = (points[row, 0] - q[0]) * q[4] - q[8]
        d1 = (points[row, 1] - q[1]) * q[5] - q[9]
        d2 = (points[row, 2] - q[2]) * q[6] - q[10]
        s3: float = (d0 * d0 + d1 * d1) + d2 * d2  # typed: numpy stubs give Any
        return s3
    if m == 2:
        d0 = (points[row, 0] - q[0]) * q[4] - q[8]
        d1 = (points[row, 1] - q[1]) * q[5] - q[9]
        s2: float = d0 * d0 + d1 * d1  # typed: numpy stubs give Any
        return s2
    if m == 4:
        d0 = (points[row, 0] - q[0]) * q[4] - q[8]
        d1 = (points[row, 1] - q[1]) * q[5] - q[9]
        d2 = (points[row, 2] - q[2]) * q[6] - q[10]
        d3 = (points[row, 3] - q[3]) * q[7] - q[11]
        s4: float = ((d0 * d0 + d1 * d1) + d2 * d2) + d3 * d3  # typed: numpy stubs give Any
        return s4
    return sq_tree_s(points, lo, f, row, x)


@njit(cache=True, inline="always")
def sq_lanes_q(
    points: np.ndarray, lo: np.ndarray, f: np.ndarray, row: int, x: np.ndarray, q: _Hoisted
) -> float:
    """``sq_lanes_s`` with ``q = _hoist(lo, f, x)``, dimensions 2, 3 and 4 written out as in
    ``sq_tree_q``: the even lane, then the odd one, then their sum."""
    m = x.shape[0]
    if m == 3:
        d0 = (points[row, 0] - q[0]) * q[4] - q[8]
        d1 = (points[row, 1] - q[1]) * q[5] - q[9]
        d2 = (points[row, 2] - q[2]) * q[6] - q[10]
        s3: float = (d0 * d0 + d2 * d2) + d1 * d1  # typed: numpy stubs give Any
        return s3
    if m == 2:
        d0 = (points[row, 0] - q[0]) * q[4] - q[8]
        d1 = (points[row, 1] - q[1]) * q[5] - q[9]
        s2: float = d0 * d0 + d1 * d1  # typed: numpy stubs give Any
        return s2
    if m == 4:
        d0 = (points[row, 0] - q[0]) * q[4] - q[8]
        d1 = (points[row, 1] - q[1]) * q[5] - q[9]
        d2 = (points[row, 2] - q[2]) * q[6] - q[10]
        d3 = (points[row, 3] - q[3]) * q[7] - q[11]
        s4: float = (d0 * d0 + d2 * d2) + (d1 * d1 + d3 * d3)  # typed: numpy stubs give Any
        return s4
    return sq_lanes_s(points, lo, f, row, x)


# -- scipy's heaps -------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _remove(pri: np.ndarray, item: np.ndarray, n: int) -> int:
    """Remove the top of a binary heap of ``n`` (least ``pri`` first; scipy's ``heappop``):
    the searches write its sift-down out where they run it per point or node, and the push's
    sift-up beside it (a call taking arrays costs reference counts every time)."""
    pri[0] = pri[n - 1]
    item[0] = item[n - 1]
    n -= 1
    i = 0
    j = 1
    k = 2
    while (j < n and pri[i] > pri[j]) or (k < n and pri[i] > pri[k]):
        c = k if k < n and pri[j] > pri[k] else j
        pri[i], pri[c] = pri[c], pri[i]
        item[i], item[c] = item[c], item[i]
        i = c
        j = 2 * i + 1
        k = 2 * i + 2
    return n


# -- one tree ------------------------------------------------------------------------------------
#
# Every tree search walks a tree as scipy's query_single_point does: node records (scipy's
# nodeinfo pool) hold a node (iscr[r, 0]), the squared distance from the query to the node's
# cell (fscr[r, 0]) and each dimension's share of it (fscr[r, 2:]); the open records wait in a
# priority queue (fscr[:, 1], iscr[:, 1]). ``_walk`` is that walk, written once: the root's
# record, the split of an inner node's record (the record becomes the child on the query's side,
# a new one the other child, its distance grown by the split's, the nearer of the two walked on
# and the other queued) and the queue's pushes and removals, written out in it rather than as
# calls (calls taking the arrays, the queue as column views, cost a seventh of a query's
# instructions in reference counts and strided indexing). The two searches differ only in what
# they do at a leaf and when they prune, a flag each passes as a constant.


@njit(cache=True, inline="always")
def _root_record(
    box: np.ndarray, x: np.ndarray, root: int, fscr: np.ndarray, iscr: np.ndarray
) -> None:
    """Record 0: the root, at the squared distance from ``x`` to the data's box."""
    iscr[0, 0] = root
    fscr[0, 0] = 0.0
    for i in range(x.shape[0]):
        s = 0.0
        t = x[i] - box[1, i]
        if t > s:
            s = t
        else:
            t = box[0, i] - x[i]
            if t > s:
                s = t
        s = s * s
        fscr[0, 2 + i] = s
        fscr[0, 0] += s


@njit(cache=True)
def tree_query(
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    root: int,
    box: np.ndarray,
    points: np.ndarray,
    x: np.ndarray,
    kmax: int,
    bound: float,
    fscr: np.ndarray,
    iscr: np.ndarray,
    out_d: np.ndarray,
    out_j: np.ndarray,
) -> int:
    """``tree_query_s`` of unscaled points (``lo = 0``, ``f = 1``: the same bits)."""
    m = points.shape[1]
    return tree_query_s(
        nodes,
        splits,
        perm,
        root,
        box,
        points,
        np.zeros(m),
        np.ones(m),
        x,
        kmax,
        bound,
        fscr,
        iscr,
        out_d,
        out_j,
    )


_LOOSE = 1 + 1e-9  # pruning slack of forest_nearest_mixed: visits a little more, never less


@njit(cache=True, inline="always")
def _walk(
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    root: int,
    box: np.ndarray,
    points: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    x: np.ndarray,
    mixed: bool,
    kmax: int,
    dub: float,
    boundary: int,
    best2: float,
    fscr: np.ndarray,
    iscr: np.ndarray,
    out_d: np.ndarray,
    out_j: np.ndarray,
) -> tuple[int, float]:
    """The walk of "one tree" above, written once for both searches: ``mixed`` False is
    ``tree_query_s`` (the ``kmax`` nearest below the squared bound ``dub``, the neighbour heap,
    scipy's, of -d, in the outputs until its heapsort; a record past the bound ends the walk),
    True is ``_nearest_mixed_tree`` (the least squared distance below ``best2``; a record past
    it is dropped and the next one taken). Each caller passes ``mixed`` as a constant, and the
    walk is inlined into it, so each search is compiled with its own branch only. Returns
    ``(found, best2)``."""
    m = x.shape[0]
    q = _hoist(lo, f, x)
    n_rec = 1
    ni1 = 0
    _root_record(box, x, root, fscr, iscr)
    q_n = 0
    nb_pri = out_d
    nb_idx = out_j
    nb_n = 0
    while True:
        node = iscr[ni1, 0]
        pop = False
        if nodes[node, SPLIT_DIM] == -1:
            for i in range(nodes[node, START], nodes[node, END]):
                row = perm[i]
                if mixed:
                    d = (
                        sq_tree_q(points, lo, f, row, x, q)
                        if row < boundary
                        else sq_lanes_q(points, lo, f, row, x, q)
                    )
                    if d < best2:
                        best2 = d
                    continue
                d = sq_tree_q(points, lo, f, row, x, q)
                if d < dub:
                    if nb_n == kmax:  # the heap's top (the farthest) out
                        nb_n -= 1
                        nb_pri[0] = nb_pri[nb_n]
                        nb_idx[0] = nb_idx[nb_n]
                        a = 0
                        j = 1
                        k = 2
                        while (j < nb_n and nb_pri[a] > nb_pri[j]) or (
                            k < nb_n and nb_pri[a] > nb_pri[k]
                        ):
                            c = k if k < nb_n and nb_pri[j] > nb_pri[k] else j
                            nb_pri[a], nb_pri[c] = nb_pri[c], nb_pri[a]
                            nb_idx[a], nb_idx[c] = nb_idx[c], nb_idx[a]
                            a = c
                            j = 2 * a + 1
                            k = 2 * a + 2
                    a = nb_n  # the point in
                    nb_n += 1
                    nb_pri[a] = -d
                    nb_idx[a] = row
                    while a > 0 and nb_pri[a] < nb_pri[(a - 1) // 2]:
                        up = (a - 1) // 2
                        nb_pri[a], nb_pri[up] = nb_pri[up], nb_pri[a]
                        nb_idx[a], nb_idx[up] = nb_idx[up], nb_idx[a]
                        a = up
                    if nb_n == kmax:
                        dub = -nb_pri[0]
            pop = True
        elif fscr[ni1, 0] > (best2 * _LOOSE if mixed else dub):
            if not mixed:
                break
            pop = True
        else:
            ni2 = n_rec  # the split: ni1 the near child, ni2 the far one
            n_rec += 1
            for i in range(m):
                fscr[ni2, 2 + i] = fscr[ni1, 2 + i]
            fscr[ni2, 0] = fscr[ni1, 0]
            sd = nodes[node, SPLIT_DIM]
            split = splits[node]
            if x[sd] < split:
                iscr[ni1, 0] = nodes[node, LESS]
                iscr[ni2, 0] = nodes[node, GREATER]
                side = split - x[sd]
            else:
                iscr[ni1, 0] = nodes[node, GREATER]
                iscr[ni2, 0] = nodes[node, LESS]
                side = x[sd] - split
            side = side * side
            fscr[ni2, 0] += side - fscr[ni2, 2 + sd]
            fscr[ni2, 2 + sd] = side
            if fscr[ni1, 0] > fscr[ni2, 0]:
                ni1, ni2 = ni2, ni1
            if fscr[ni2, 0] <= (best2 * _LOOSE if mixed else dub):
                a = q_n  # the far child queued
                q_n += 1
                fscr[a, 1] = fscr[ni2, 0]
                iscr[a, 1] = ni2
                while a > 0 and fscr[a, 1] < fscr[(a - 1) // 2, 1]:
                    up = (a - 1) // 2
                    fscr[a, 1], fscr[up, 1] = fscr[up, 1], fscr[a, 1]
                    iscr[a, 1], iscr[up, 1] = iscr[up, 1], iscr[a, 1]
                    a = up
        if pop:
            if q_n == 0:
                break
            ni1 = iscr[0, 1]
            q_n -= 1  # the queue's top out
            fscr[0, 1] = fscr[q_n, 1]
            iscr[0, 1] = iscr[q_n, 1]
            a = 0
            j = 1
            k = 2
            while (j < q_n and fscr[a, 1] > fscr[j, 1]) or (k < q_n and fscr[a, 1] > fscr[k, 1]):
                c = k if k < q_n and fscr[j, 1] > fscr[k, 1] else j
                fscr[a, 1], fscr[c, 1] = fscr[c, 1], fscr[a, 1]
                iscr[a, 1], iscr[c, 1] = iscr[c, 1], iscr[a, 1]
                a = c
                j = 2 * a + 1
                k = 2 * a + 2
    return nb_n, best2


@njit(cache=True)
def tree_query_s(
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    root: int,
    box: np.ndarray,
    points: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    x: np.ndarray,
    kmax: int,
    bound: float,
    fscr: np.ndarray,
    iscr: np.ndarray,
    out_d: np.ndarray,
    out_j: np.ndarray,
) -> int:
    """``cKDTree.query(x, k=kmax, distance_upper_bound=bound)`` of one tree of a forest.

    The tree's nodes are rows of ``nodes``/``splits`` from ``root`` on (children as row
    numbers), its leaves' points ``(points[perm[start:end]] - lo) * f``; ``box`` its data's (mins,
    maxes). Writes the distances (ascending; inf past the found) and the point rows (-1 past
    the found) to ``out_d[:kmax]``, ``out_j[:kmax]`` and returns how many were found.
    ``fscr (s, dim + 2)`` and ``iscr (s, 2)`` are scratch with ``s`` > the tree's node count;
    the outputs are the neighbour heap's scratch too.
    """
    found, _ = _walk(
        nodes,
        splits,
        perm,
        root,
        box,
        points,
        lo,
        f,
        x,
        False,
        kmax,
        bound * bound,
        0,
        0.0,
        fscr,
        iscr,
        out_d,
        out_j,
    )
    nb_n = found
    for i in range(found - 1, -1, -1):  # scipy's heapsort, the largest first
        top_p = out_d[0]
        top_j = out_j[0]
        nb_n = _remove(out_d, out_j, nb_n)
        out_d[i] = np.sqrt(-top_p)
        out_j[i] = top_j
    for i in range(found, kmax):
        out_d[i] = np.inf
        out_j[i] = -1
    return found


# -- a forest: the levels of a GroupedIndex ----------------------------------------------------
#
# ``trees[t] = (root node row or -1 for a group searched by brute force, start, end)``: the
# tree's points are ``points[perm[start:end]]`` (a brute-force group's in insertion order);
# ``boxes[t]`` its data's (mins, maxes). ``levels[l] = (first point, stop, all-points tree)``,
# ``level_groups[l, g]`` the tree of group ``g`` in level ``l`` (-1: none). The points past
# ``n_indexed`` are the unindexed tail, scanned point by point.

_MARGIN = 1 + 1e-12  # a group tree's bound inflation (rounding never drops the true best)


@njit(cache=True)
def _brute_nearest(
    points: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    perm: np.ndarray,
    a: int,
    b: int,
    x: np.ndarray,
) -> tuple[float, int]:
    """First least ``sq_lanes`` among ``points[perm[a:b]]``: (distance, row)."""
    q = _hoist(lo, f, x)
    best = np.inf
    best_i = a
    for i in range(a, b):
        d2 = sq_lanes_q(points, lo, f, perm[i], x, q)
        if d2 < best:
            best = d2
            best_i = i
    return np.sqrt(best), perm[best_i]


@njit(cache=True)
def forest_nearest(
    points: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    n_indexed: int,
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    trees: np.ndarray,
    boxes: np.ndarray,
    levels: np.ndarray,
    x: np.ndarray,
    fscr: np.ndarray,
    iscr: np.ndarray,
) -> tuple[float, int]:
    """``GroupedIndex.nearest``: (distance, row) of the nearest point, (inf, -1) when empty."""
    best_d = np.inf
    best_j = -1
    od = np.empty(1)
    oj = np.empty(1, dtype=np.int64)
    for lv in range(levels.shape[0]):
        t = levels[lv, 2]
        tree_query_s(
            nodes,
            splits,
            perm,
            trees[t, 0],
            boxes[t],
            points,
            lo,
            f,
            x,
            1,
            np.inf,
            fscr,
            iscr,
            od,
            oj,
        )
        if od[0] < best_d:
            best_d = od[0]
            best_j = oj[0]
    n = points.shape[0]
    if n > n_indexed:
        q = _hoist(lo, f, x)
        best2 = np.inf
        j = n_indexed
        for i in range(n_indexed, n):
            d2 = sq_lanes_q(points, lo, f, i, x, q)
            if d2 < best2:
                best2 = d2
                j = i
        d = np.sqrt(best2)
        if d < best_d:
            best_d = d
            best_j = j
    return best_d, best_j


@njit(cache=True)
def forest_nearest_rows(
    points: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    n_indexed: int,
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    trees: np.ndarray,
    boxes: np.ndarray,
    levels: np.ndarray,
    queries: np.ndarray,
    bound: float,
    fscr: np.ndarray,
    iscr: np.ndarray,
) -> np.ndarray:
    """``GroupedIndex.nearest_rows``: the nearest distance of each query (inf beyond bound
    where a tree says so)."""
    m = queries.shape[0]
    out = np.full(m, np.inf)
    od = np.empty(1)
    oj = np.empty(1, dtype=np.int64)
    n = points.shape[0]
    for r in range(m):
        x = queries[r]
        best = np.inf
        for lv in range(levels.shape[0]):
            t = levels[lv, 2]
            tree_query_s(
                nodes,
                splits,
                perm,
                trees[t, 0],
                boxes[t],
                points,
                lo,
                f,
                x,
                1,
                bound,
                fscr,
                iscr,
                od,
                oj,
            )
            if od[0] < best:
                best = od[0]
        if n > n_indexed:
            q = _hoist(lo, f, x)
            best2 = np.inf
            for i in range(n_indexed, n):
                d2 = sq_lanes_q(points, lo, f, i, x, q)
                if d2 < best2:
                    best2 = d2
            d = np.sqrt(best2)
            if d < best:
                best = d
        out[r] = best
    return out


@njit(cache=True)
def forest_best(
    points: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    groups: np.ndarray,
    n_indexed: int,
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    trees: np.ndarray,
    boxes: np.ndarray,
    levels: np.ndarray,
    level_groups: np.ndarray,
    x: np.ndarray,
    weights: np.ndarray,
    max_group: int,
    probe: int,
    fscr: np.ndarray,
    iscr: np.ndarray,
) -> tuple[float, float, int, float]:
    """``GroupedIndex.best``: (perf, distance, row, nearest distance) of the least
    ``distance * weights[group]`` among groups ``<= max_group``."""
    best_p = np.inf
    best_d = np.inf
    best_j = -1
    near = np.inf
    n = points.shape[0]
    if n > n_indexed:
        # The first least ``sqrt(d2) * weights[g]`` of the tail. A point no nearer than an
        # earlier one of its group cannot be less (the square root and the product round
        # monotonically) and is skipped without its square root; the nearest distance is the
        # root of the least ``d2`` (the same monotonicity).
        p_min = np.inf
        d_at = np.inf
        j = -1
        near2 = np.inf
        group_d2 = np.full(weights.shape[0], np.inf)  # least d2 so far of each group
        q = _hoist(lo, f, x)
        for i in range(n_indexed, n):
            d2 = sq_lanes_q(points, lo, f, i, x, q)
            if d2 < near2:
                near2 = d2
            g = groups[i]
            if g > max_group:
                if j < 0:  # p = inf, the first point's
                    d_at = np.sqrt(d2)
                    j = i
            elif d2 < group_d2[g]:
                group_d2[g] = d2
                d = np.sqrt(d2)
                p = d * weights[g]
                if j < 0 or p < p_min:
                    p_min = p
                    d_at = d
                    j = i
        near = np.sqrt(near2)
        if p_min < np.inf:
            best_p = p_min
            best_d = d_at
            best_j = j
    od = np.empty(probe)
    oj = np.empty(probe, dtype=np.int64)
    od1 = np.empty(1)
    oj1 = np.empty(1, dtype=np.int64)
    n_groups = level_groups.shape[1]
    for lv in range(levels.shape[0]):
        t = levels[lv, 2]
        size = trees[t, 2] - trees[t, 1]
        k = min(probe, size)
        tree_query_s(
            nodes,
            splits,
            perm,
            trees[t, 0],
            boxes[t],
            points,
            lo,
            f,
            x,
            k,
            np.inf,
            fscr,
            iscr,
            od,
            oj,
        )
        if od[0] < near:
            near = od[0]
        i_min = 0
        p_min = np.inf
        for i in range(k):
            g = groups[oj[i]]
            p = np.inf if g > max_group else od[i] * weights[g]
            if i == 0 or p < p_min:
                p_min = p
                i_min = i
        if p_min < best_p:
            best_p = p_min
            best_d = od[i_min]
            best_j = oj[i_min]
        if k == size:
            continue
        reach = od[k - 1]
        for g in range(n_groups):
            tg = level_groups[lv, g]
            if tg < 0:
                continue
            if g > max_group:
                break
            w = weights[g]
            if reach * w >= best_p:
                continue
            if trees[tg, 0] < 0:
                dg, jg = _brute_nearest(points, lo, f, perm, trees[tg, 1], trees[tg, 2], x)
            else:
                found = tree_query_s(
                    nodes,
                    splits,
                    perm,
                    trees[tg, 0],
                    boxes[tg],
                    points,
                    lo,
                    f,
                    x,
                    1,
                    best_p / w * _MARGIN,
                    fscr,
                    iscr,
                    od1,
                    oj1,
                )
                if found == 0:
                    continue
                dg = od1[0]
                jg = oj1[0]
            p = dg * w
            if p < best_p:
                best_p = p
                best_d = dg
                best_j = jg
    return best_p, best_d, best_j, near


@njit(cache=True)
def forest_knn(
    points: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    groups: np.ndarray,
    n_indexed: int,
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    trees: np.ndarray,
    boxes: np.ndarray,
    levels: np.ndarray,
    level_groups: np.ndarray,
    x: np.ndarray,
    k: int,
    group: int,
    fscr: np.ndarray,
    iscr: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``GroupedIndex.knn_raw``: the ``k`` nearest points of one group, (distances, rows),
    ascending distance, ties in the order: levels (each as its tree or scan lists them), then
    the tail.

    That is the first ``k`` of a stable sort (``np.argsort(kind="mergesort")``) of the
    candidates listed in that order: a level's scanned group as its points come, each tree's
    ``k`` nearest as it returns them, the tail's points of the group as they come. They are
    kept by ``_keep_first``, so that no candidate list is gathered nor sorted (a scanned group
    has up to ``BRUTE_GROUP`` points, a stable sort of them was most of a call): the first
    ``k`` of a stable sort of a list are each part's first ``k``, sorted stably together."""
    n = points.shape[0]
    kk = max(k, 0)
    out_d = np.empty(kk)
    out_j = np.empty(kk, dtype=np.int64)
    od = np.empty(kk)
    oj = np.empty(kk, dtype=np.int64)
    c = 0
    if kk == 0:
        return out_d, out_j
    q = _hoist(lo, f, x)
    for lv in range(levels.shape[0]):
        if group >= level_groups.shape[1]:
            break
        tg = level_groups[lv, group]
        if tg < 0:
            continue
        a = trees[tg, 1]
        b = trees[tg, 2]
        if trees[tg, 0] < 0:
            for i in range(a, b):
                row = perm[i]
                c = _keep_first(out_d, out_j, c, np.sqrt(sq_lanes_q(points, lo, f, row, x, q)), row)
        else:
            found = tree_query_s(
                nodes,
                splits,
                perm,
                trees[tg, 0],
                boxes[tg],
                points,
                lo,
                f,
                x,
                min(kk, b - a),
                np.inf,
                fscr,
                iscr,
                od,
                oj,
            )
            for r in range(found):
                c = _keep_first(out_d, out_j, c, od[r], oj[r])
    for i in range(n_indexed, n):
        if groups[i] == group:
            c = _keep_first(out_d, out_j, c, np.sqrt(sq_lanes_q(points, lo, f, i, x, q)), i)
    return out_d[:c], out_j[:c]


@njit(cache=True, inline="always")
def _after(a: float, e: float) -> bool:
    """Whether ``a`` sorts after ``e`` in numpy's order of floats (NaN last)."""
    later: bool = a > e or (a != a and e == e)
    return later


@njit(cache=True, inline="always")
def _keep_first(out_d: np.ndarray, out_j: np.ndarray, c: int, d: float, j: int) -> int:
    """Candidate ``(d, j)``, the next of a list, into ``out_d[:c]``, ``out_j[:c]``: the list's
    first ``c`` so far in a stable sort by ``d`` (at most ``out_d``'s length). It goes after
    every kept candidate it does not sort before, as a stable sort places it; returns ``c``."""
    k = out_d.shape[0]
    if c == k:
        if not _after(out_d[k - 1], d):
            return c
        pos = k - 1
    else:
        pos = c
        c += 1
    while pos > 0 and _after(out_d[pos - 1], d):
        out_d[pos] = out_d[pos - 1]
        out_j[pos] = out_j[pos - 1]
        pos -= 1
    out_d[pos] = d
    out_j[pos] = j
    return c


@njit(cache=True)
def _nearest_mixed_tree(
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    root: int,
    box: np.ndarray,
    points: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    x: np.ndarray,
    boundary: int,
    best2: float,
    fscr: np.ndarray,
    iscr: np.ndarray,
) -> float:
    """Least squared distance below ``best2`` among one tree's points, each summed as a tree
    sums it if its row is below ``boundary``, else as ``einsum`` does (``sq_lanes``)."""
    _, best2 = _walk(
        nodes,
        splits,
        perm,
        root,
        box,
        points,
        lo,
        f,
        x,
        True,
        0,
        0.0,
        boundary,
        best2,
        fscr,
        iscr,
        fscr[0],
        iscr[0],
    )
    return best2


@njit(cache=True)
def forest_nearest_mixed(
    points: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    n_indexed: int,
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    trees: np.ndarray,
    boxes: np.ndarray,
    levels: np.ndarray,
    x: np.ndarray,
    boundary: int,
    fscr: np.ndarray,
    iscr: np.ndarray,
) -> float:
    """The nearest distance to ``x`` with each point's distance summed as the tree form below
    row ``boundary`` and as the two-lane form from it on (see ``EpisodicMemory.distances``):
    only the value counts, not which point gives it, so any exact search will do: the newest
    points first (the tail, then the mid level, then the big one), which are mostly the nearest
    to an iteration's outcomes, so that the trees' descents start with a small bound."""
    q = _hoist(lo, f, x)
    best2 = np.inf
    for i in range(n_indexed, points.shape[0]):
        d = (
            sq_tree_q(points, lo, f, i, x, q)
            if i < boundary
            else sq_lanes_q(points, lo, f, i, x, q)
        )
        if d < best2:
            best2 = d
    for lv in range(levels.shape[0] - 1, -1, -1):
        t = levels[lv, 2]
        best2 = _nearest_mixed_tree(
            nodes,
            splits,
            perm,
            trees[t, 0],
            boxes[t],
            points,
            lo,
            f,
            x,
            boundary,
            best2,
            fscr,
            iscr,
        )
    nearest: float = np.sqrt(best2)  # a typed local: numpy's stubs give Any, casts do not compile
    return nearest


# -- the memories' entry points: raw queries, the stored rows bound once ---------------------------
#
# The episodic memory asks these several times an iteration. Each takes the whole points buffer
# and its filled length (the buffer is rebound only when it reallocates, not at every add) and
# the query as stored points are (raw), scaled here as numpy's ``(raw - lo) * factor`` scales
# it: the same two roundings per component, so the same bits as a query scaled beforehand. One
# compiled call per question: the numpy scaling and the argument packing were a third of one.


@njit(cache=True, inline="always")
def _scaled(raw: np.ndarray, lo: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``(raw - lo) * f``, component by component as numpy computes it."""
    x = np.empty(lo.shape[0])
    for i in range(lo.shape[0]):
        x[i] = (raw[i] - lo[i]) * f[i]
    return x


@njit(cache=True)
def forest_best_raw(
    data: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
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
    n: int,
    weights: np.ndarray,
    raw: np.ndarray,
    max_group: int,
) -> tuple[float, float, int, float, int]:
    """``forest_best`` of the first ``n`` rows of ``data`` for the raw query ``raw``, and the
    chosen point's group (-1 with no point): ``(perf, distance, row, nearest, group)``."""
    p, d, j, near = forest_best(
        data[:n],
        lo,
        f,
        groups,
        n_indexed,
        nodes,
        splits,
        perm,
        trees,
        boxes,
        levels,
        level_groups,
        _scaled(raw, lo, f),
        weights,
        max_group,
        probe,
        fscr,
        iscr,
    )
    g = -1 if j < 0 else int(groups[j])
    return p, d, j, near, g


@njit(cache=True)
def forest_nearest_mixed_raw(
    data: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    n_indexed: int,
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    trees: np.ndarray,
    boxes: np.ndarray,
    levels: np.ndarray,
    fscr: np.ndarray,
    iscr: np.ndarray,
    n: int,
    raw: np.ndarray,
    boundary: int,
) -> float:
    """``forest_nearest_mixed`` of the first ``n`` rows of ``data`` for the raw query ``raw``."""
    return forest_nearest_mixed(
        data[:n],
        lo,
        f,
        n_indexed,
        nodes,
        splits,
        perm,
        trees,
        boxes,
        levels,
        _scaled(raw, lo, f),
        boundary,
        fscr,
        iscr,
    )


@njit(cache=True)
def forest_knn_raw(
    data: np.ndarray,
    lo: np.ndarray,
    f: np.ndarray,
    groups: np.ndarray,
    n_indexed: int,
    nodes: np.ndarray,
    splits: np.ndarray,
    perm: np.ndarray,
    trees: np.ndarray,
    boxes: np.ndarray,
    levels: np.ndarray,
    level_groups: np.ndarray,
    fscr: np.ndarray,
    iscr: np.ndarray,
    n: int,
    raw: np.ndarray,
    k: int,
    group: int,
) -> tuple[np.ndarray, np.ndarray]:
    """``forest_knn`` of the first ``n`` rows of ``data`` for the raw query ``raw``."""
    return forest_knn(
        data[:n],
        lo,
        f,
        groups,
        n_indexed,
        nodes,
        splits,
        perm,
        trees,
        boxes,
        levels,
        level_groups,
        _scaled(raw, lo, f),
        k,
        group,
        fscr,
        iscr,
    )
