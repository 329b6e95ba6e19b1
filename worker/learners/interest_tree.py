"""One outcome space's partition into regions of interest (docs/model.md, "Interest model").

A region is a box in normalized units. Leaves hold their points in arrival order, each with an
interest and the strategy that produced it (stored once per tree, see ``_Points``). A leaf's
interest for a strategy is the mean interest of its last ``window`` points of that strategy (0 if
none). A leaf holding more than ``threshold`` points is cut in two by ``choose_cut``; where no
cut is allowed it waits for more points (and is tried again at each new point).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator

import numpy as np

from worker.learners.buffers import RowBuffer


def choose_cut(
    coords: np.ndarray, interests: np.ndarray, lo: np.ndarray, hi: np.ndarray, min_width: float
) -> tuple[int, float] | None:
    """The spec's cut of a leaf: ``(dimension, cut)`` or ``None`` when no cut is allowed.

    Candidate cut per dimension: the median of the points' coordinates. Points ``< cut`` go left.
    A candidate is allowed when both sides hold a point and both sides are at least
    ``min_width`` wide. Among the allowed, the largest ``|mean interest left - mean interest
    right|`` wins (all the points, whatever their strategy); ties go to the lowest dimension.
    """
    n = coords.shape[0]
    cuts = np.median(coords, axis=0)
    left = coords < cuts
    n_left = left.sum(axis=0)
    n_right = n - n_left
    ok = (n_left > 0) & (n_right > 0) & (cuts - lo >= min_width) & (hi - cuts >= min_width)
    if not ok.any():
        return None
    # Not ``interests @ left``: a matrix product goes to OpenBLAS, whose per-CPU kernels sum in
    # different orders; numpy's own reduction sums in one order on every CPU.
    sum_left = np.where(left, interests[:, None], 0.0).sum(axis=0)
    total = interests.sum()
    with np.errstate(invalid="ignore", divide="ignore"):
        gap = np.abs(sum_left / n_left - (total - sum_left) / n_right)
    gap = np.where(ok, gap, -np.inf)
    dim = int(np.argmax(gap))  # first maximum: the lowest index among ties
    return dim, float(cuts[dim])


class _Points:
    """Every point of one tree, in arrival order: coordinates, interest, strategy.

    A leaf holds only the arrival numbers of its points: a point costs a few dozen bytes
    (an array object per point cost ~200), and a split or a best-point search reads the
    leaf's points in one fancy index.
    """

    def __init__(self, dim: int) -> None:
        self.coords = RowBuffer((dim,))
        self.interests = RowBuffer(())
        self.strategies = RowBuffer((), np.int8)

    def add(self, x: np.ndarray, interest: float, strategy: int) -> int:
        k = len(self.interests)
        self.coords.append(x)
        self.interests.append(interest)
        self.strategies.append(strategy)
        return k


class Region:
    """A box of a space; a leaf (with points) or an inner node (with two children)."""

    __slots__ = (
        "cut",
        "dim",
        "hi",
        "ids",
        "left",
        "lo",
        "recent",
        "right",
        "slot",
        "store",
    )

    def __init__(
        self, lo: np.ndarray, hi: np.ndarray, n_strategies: int, window: int, store: _Points
    ) -> None:
        self.lo = lo
        self.hi = hi
        self.dim = -1
        self.cut = 0.0
        self.left: Region | None = None
        self.right: Region | None = None
        self.store = store
        self.ids: list[int] = []  # its points' arrival numbers, in order
        self.recent: list[deque[float]] = [deque(maxlen=window) for _ in range(n_strategies)]
        self.slot = -1  # its row in the interest model's table, for a leaf

    @property
    def is_leaf(self) -> bool:
        return self.left is None

    @property
    def n_points(self) -> int:
        return len(self.ids)

    @property
    def coords(self) -> np.ndarray:
        """Its points' coordinates ``(n, dim)``, in arrival order."""
        return self.store.coords.view[self.ids]

    @property
    def interests(self) -> np.ndarray:
        return self.store.interests.view[self.ids]

    @property
    def strategies(self) -> np.ndarray:
        return self.store.strategies.view[self.ids]

    def interest(self, strategy: int) -> float:
        r = self.recent[strategy]
        return sum(r) / len(r) if r else 0.0

    def interest_row(self) -> list[float]:
        return [self.interest(s) for s in range(len(self.recent))]

    def _push(self, k: int, interest: float, strategy: int) -> None:
        self.ids.append(k)
        self.recent[strategy].append(interest)

    def best_point(self, strategy: int) -> np.ndarray | None:
        """The point of highest interest among its points of ``strategy`` (first on ties)."""
        if not self.ids:
            return None
        ids = np.asarray(self.ids)
        mine = ids[self.store.strategies.view[ids] == strategy]
        if mine.size == 0:
            return None
        values = self.store.interests.view[mine]
        values = np.where(np.isnan(values), -np.inf, values)  # a NaN never wins
        if not (values > -np.inf).any():
            return None
        best: np.ndarray = self.store.coords.view[mine[int(np.argmax(values))]].copy()
        return best


class RegionTree:
    """The regions of one space, from the whole space (normalized ``[0, 1]^dim``) down."""

    def __init__(
        self, dim: int, n_strategies: int, *, window: int, threshold: int, min_width: float
    ) -> None:
        self.dim = dim
        self.n_strategies = n_strategies
        self.window = window
        self.threshold = threshold
        self.min_width = min_width
        self.points = _Points(dim)
        self.root = self._region(np.zeros(dim), np.ones(dim))

    def _region(self, lo: np.ndarray, hi: np.ndarray) -> Region:
        return Region(lo, hi, self.n_strategies, self.window, self.points)

    def leaf_for(self, x: np.ndarray) -> Region:
        node = self.root
        if node.left is None:
            return node
        xs = x.tolist()
        while node.left is not None:
            node = node.left if xs[node.dim] < node.cut else node.right  # type: ignore[assignment]
        return node

    def add(
        self, x: np.ndarray, interest: float, strategy: int
    ) -> tuple[Region, tuple[Region, Region] | None]:
        """Add a point (normalized coordinates). Returns the leaf it went to and, if that leaf
        split, its two children (the leaf is then an inner node)."""
        leaf = self.leaf_for(x)
        leaf._push(self.points.add(x, interest, strategy), interest, strategy)
        children = self._split(leaf) if leaf.n_points > self.threshold else None
        return leaf, children

    def _split(self, leaf: Region) -> tuple[Region, Region] | None:
        ids = np.asarray(leaf.ids)
        coords = self.points.coords.view[ids]
        interests = self.points.interests.view[ids]
        cut = choose_cut(coords, interests, leaf.lo, leaf.hi, self.min_width)
        if cut is None:
            return None
        dim, value = cut
        hi_left = leaf.hi.copy()
        hi_left[dim] = value
        lo_right = leaf.lo.copy()
        lo_right[dim] = value
        left = self._region(leaf.lo, hi_left)
        right = self._region(lo_right, leaf.hi)
        strategies = self.points.strategies.view[ids].tolist()
        below = (coords[:, dim] < value).tolist()
        for k, v, s, b in zip(ids.tolist(), interests.tolist(), strategies, below, strict=True):
            (left if b else right)._push(k, v, s)
        leaf.dim, leaf.cut, leaf.left, leaf.right = dim, value, left, right
        leaf.ids = []
        leaf.recent = []
        return left, right

    def leaves(self) -> Iterator[Region]:
        """Leaves in tree order (left before right, depth first)."""
        stack = [self.root]
        while stack:
            node = stack.pop()
            if node.left is None:
                yield node
            else:
                stack.append(node.right)  # type: ignore[arg-type]
                stack.append(node.left)
