"""The index as it was before its searches were compiled: cKDTree queries and numpy scans.

Kept as the oracle of ``test_kd_search``: the compiled index must answer what this one answers,
bit for bit and tie for tie (the learners' runs depend on which of equal candidates is returned).
Its design is described in ``worker/learners/nn/index.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from worker.learners.buffers import RowBuffer

BIG_FRACTION = 0.2
PROBE = 16  # points examined by the first query of a least-perf search
BRUTE_GROUP = 384  # a group this small is searched point by point, cheaper than a tree query
MIN_TAIL = 256


def _tree(points: np.ndarray) -> cKDTree:
    # Unbalanced, uncompacted trees build about twice as fast and query as fast on these data.
    return cKDTree(points, leafsize=16, balanced_tree=False, compact_nodes=False)


@dataclass
class _Level:
    """KD-trees over the points ``[start, stop)``; tree indices map back through ``ids``."""

    start: int
    stop: int
    tree: cKDTree
    # group -> (its tree, or None when small enough for brute force; its points; their indices)
    group_trees: dict[int, tuple[cKDTree | None, np.ndarray, np.ndarray]]
    group_order: list[int]  # ascending

    @classmethod
    def build(
        cls,
        points: np.ndarray,
        groups: np.ndarray,
        start: int,
        stop: int,
        grouped: bool = True,
        brute_group: int = 0,
    ) -> _Level:
        pts = points[start:stop]
        if not grouped:
            return cls(start, stop, _tree(pts), {}, [])
        grp = groups[start:stop]
        order = np.argsort(grp, kind="stable")
        keys, starts = np.unique(grp[order], return_index=True)
        ends = [*starts[1:].tolist(), stop - start]
        trees = {}
        for g, a, b in zip(keys.tolist(), starts.tolist(), ends, strict=True):
            ids = order[a:b]
            gpts = pts[ids]
            trees[g] = (_tree(gpts) if b - a > brute_group else None, gpts, ids + start)
        return cls(start, stop, _tree(pts), trees, keys.tolist())


def _brute_nearest(points: np.ndarray, q: np.ndarray) -> tuple[float, int]:
    diff = points - q
    d2 = np.einsum("ij,ij->i", diff, diff)
    j = int(d2.argmin())
    return math.sqrt(d2[j]), j


def _brute_knn(points: np.ndarray, q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    diff = points - q
    d = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    order = np.argsort(d, kind="stable")[:k]
    return d[order], order


class GroupedIndex:
    """Exact nearest, k-nearest-in-group and least-weighted-distance queries over a growing set.

    Point ``j`` (insertion order, from 0) has coordinates ``points[j]`` and integer group
    ``groups[j] >= 0``. With ``grouped=False`` no per-group trees are built: only ``nearest``
    and ``nearest_rows`` may be asked.
    """

    def __init__(
        self,
        dim: int,
        *,
        big_fraction: float = BIG_FRACTION,
        min_tail: int = MIN_TAIL,
        grouped: bool = True,
        brute_group: int = BRUTE_GROUP,
    ) -> None:
        self.dim = dim
        self.grouped = grouped
        self.brute_group = brute_group
        self.big_fraction = big_fraction
        self.min_tail = min_tail
        self._points = RowBuffer((dim,))
        self._groups = RowBuffer((), np.int64)
        self._levels: list[_Level] = []
        self._n_indexed = 0
        self._sync_at = min_tail  # index once the tail exceeds this many points
        self.rebuilds = 0

    def __len__(self) -> int:
        return len(self._points)

    @property
    def points(self) -> np.ndarray:
        return self._points.view

    @property
    def groups(self) -> np.ndarray:
        return self._groups.view

    def add(self, points: np.ndarray, groups: np.ndarray) -> None:
        """Append points ``(m, dim)`` with their groups ``(m,)``; queries see them at once."""
        self._points.extend(points)
        self._groups.extend(groups)

    # -- the trees -------------------------------------------------------------------------------

    def sync(self, force: bool = False) -> None:
        """Index the tail if it has grown past its share (with ``force``: index everything)."""
        n = len(self._points)
        if force:
            if n == self._n_indexed and len(self._levels) <= 1:
                return
        elif n <= self._sync_at:  # the cheap test every query makes
            return
        pts, groups = self._points.view, self._groups.view
        big = self._levels[0].stop if self._levels else 0
        if force or n - big > self.big_fraction * big:
            self._levels = [_Level.build(pts, groups, 0, n, self.grouped, self.brute_group)]
        else:
            self._levels = [
                self._levels[0],
                _Level.build(pts, groups, big, n, self.grouped, self.brute_group),
            ]
        self._n_indexed = n
        self._sync_at = n + max(self.min_tail, int(2 * math.sqrt(n)))
        self.rebuilds += 1

    def _tail(self) -> tuple[np.ndarray, np.ndarray]:
        a = self._n_indexed
        return self._points.view[a:], self._groups.view[a:]

    # -- single queries (the learners' inner loop) ------------------------------------------------

    def nearest(self, q: np.ndarray) -> tuple[float, int]:
        """Distance and index of the nearest point; ``(inf, -1)`` when empty."""
        self.sync()
        best_d, best_j = np.inf, -1
        for level in self._levels:
            d, j = level.tree.query(q)
            if d < best_d:
                best_d, best_j = float(d), level.start + int(j)
        tail, _ = self._tail()
        if tail.shape[0]:
            diff = tail - q
            d2 = np.einsum("ij,ij->i", diff, diff)
            j = int(d2.argmin())
            d = math.sqrt(d2[j])
            if d < best_d:
                best_d, best_j = d, self._n_indexed + j
        return best_d, best_j

    def nearest_rows(self, queries: np.ndarray, bound: float = np.inf) -> np.ndarray:
        """Nearest distance for each of a few queries ``(m, dim)``, in one query per level,
        for the handful of queries of one iteration. Distances beyond ``bound`` may be
        reported as inf (the search does not look further: much faster when it is small)."""
        self.sync()
        best = np.full(queries.shape[0], np.inf)
        for level in self._levels:
            d, _ = level.tree.query(queries, distance_upper_bound=bound)
            np.minimum(best, d, out=best)
        tail, _ = self._tail()
        if tail.shape[0]:
            diff = tail[:, None, :] - queries[None, :, :]
            d2 = np.einsum("ijk,ijk->ij", diff, diff).min(axis=0)
            np.minimum(best, np.sqrt(d2), out=best)
        return best

    def best(
        self, q: np.ndarray, weights: np.ndarray, max_group: int | None = None
    ) -> tuple[float, float, int, float]:
        """The point of least ``distance * weights[group]`` among groups ``<= max_group``.

        Returns ``(perf, distance, index, nearest)``: ``nearest`` is the distance to the nearest
        point of any group (computed on the way, for free). ``(inf, inf, -1, inf)`` when empty.
        ``weights`` must be positive and indexable by every group present.
        """
        self.sync()
        best_p, best_d, best_j, near = np.inf, np.inf, -1, np.inf
        tail, tail_groups = self._tail()
        if tail.shape[0]:
            diff = tail - q
            dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
            perf = dist * weights[tail_groups]
            if max_group is not None:
                perf[tail_groups > max_group] = np.inf
            j = int(perf.argmin())
            near = float(dist.min())
            if perf[j] < np.inf:
                best_p, best_d, best_j = float(perf[j]), float(dist[j]), self._n_indexed + j
        group_view = self._groups.view
        for level in self._levels:
            # One k-nearest query usually settles the level: its K nearest points are examined,
            # and any other point is at least d[-1] away, so its perf is at least d[-1] * w_min.
            k = min(PROBE, level.tree.n)
            d, j = level.tree.query(q, k=k)
            d, j = np.atleast_1d(d), np.atleast_1d(j) + level.start
            near = min(near, float(d[0]))
            g = group_view[j]
            perf = d * weights[g]
            if max_group is not None:
                perf[g > max_group] = np.inf
            i = int(perf.argmin())
            if perf[i] < best_p:
                best_p, best_d, best_j = float(perf[i]), float(d[i]), int(j[i])
            if k == level.tree.n:
                continue  # every point of the level examined
            reach = float(d[-1])
            for g in level.group_order:
                if max_group is not None and g > max_group:
                    break
                w = weights[g]
                if reach * w >= best_p:
                    continue  # its unexamined points cannot beat best_p
                tree, gpts, ids = level.group_trees[g]
                if tree is None:
                    dg, jg = _brute_nearest(gpts, q)
                else:
                    dg, jg = tree.query(q, distance_upper_bound=best_p / w * (1 + 1e-12))
                    if jg >= tree.n:
                        continue
                p = dg * w
                if p < best_p:
                    best_p, best_d, best_j = float(p), float(dg), int(ids[jg])
        return best_p, best_d, best_j, near

    def knn(self, q: np.ndarray, k: int, group: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points of one group: ``(distances, indices)``, ascending distance.

        Fewer than ``k`` when the group holds fewer points.
        """
        self.sync()
        dists = []
        idxs = []
        for level in self._levels:
            entry = level.group_trees.get(group)
            if entry is not None:
                tree, gpts, ids = entry
                if tree is None:
                    d, j = _brute_knn(gpts, q, k)
                else:
                    d, j = tree.query(q, k=min(k, tree.n))
                    d, j = np.atleast_1d(d), np.atleast_1d(j)
                dists.append(d)
                idxs.append(ids[j])
        tail, tail_groups = self._tail()
        if tail.shape[0]:
            sel = np.flatnonzero(tail_groups == group)
            if sel.size:
                diff = tail[sel] - q
                dists.append(np.sqrt(np.einsum("ij,ij->i", diff, diff)))
                idxs.append(sel + self._n_indexed)
        if not dists:
            return np.empty(0), np.empty(0, dtype=np.int64)
        if len(dists) == 1:
            d, j = dists[0], idxs[0]
        else:
            d, j = np.concatenate(dists), np.concatenate(idxs)
        order = np.argsort(d, kind="stable")[:k]
        return d[order], j[order]

    # -- batched queries (evaluation, analysis) ---------------------------------------------------

    def _single_level(self) -> _Level | None:
        if len(self) == 0:
            return None
        self.sync(force=True)
        return self._levels[0]

    def nearest_many(self, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest distance and index for each row of ``queries`` (inf, -1 when empty)."""
        m = queries.shape[0]
        level = self._single_level()
        if level is None:
            return np.full(m, np.inf), np.full(m, -1, dtype=np.int64)
        d, j = level.tree.query(queries)
        return np.asarray(d, dtype=float), np.asarray(j, dtype=np.int64)

    def best_many(
        self, queries: np.ndarray, weights: np.ndarray, max_group: int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``best`` for each row of ``queries``: ``(perf, index)`` arrays, exact."""
        m = queries.shape[0]
        best_p = np.full(m, np.inf)
        best_j = np.full(m, -1, dtype=np.int64)
        level = self._single_level()
        if level is None:
            return best_p, best_j
        d0, _ = level.tree.query(queries)
        for g in level.group_order:
            if max_group is not None and g > max_group:
                break
            w = weights[g]
            todo = np.flatnonzero(d0 * w < best_p)
            if todo.size == 0:
                continue
            tree, gpts, ids = level.group_trees[g]
            if tree is None:
                tree = _tree(gpts)
            bound = float(best_p[todo].max()) / w * (1 + 1e-12)  # scipy takes one bound only
            d, j = tree.query(queries[todo], distance_upper_bound=bound)
            found = j < tree.n
            p = d[found] * w
            rows = todo[found]
            better = p < best_p[rows]
            best_p[rows[better]] = p[better]
            best_j[rows[better]] = ids[j[found][better]]
        return best_p, best_j
